//! The artificial potential `U(delta)` of Fig. 4b, used by Eqs. 27-28.
//!
//! `delta` is the surface-to-surface clearance (m) between a system shape and an obstacle;
//! `U` is a speed (m/s): Eq. 27 uses it directly as the payload's repulsive velocity.
//!
//! Form (Khatib's FIRAS with the distance shifted by `delta_min`):
//!
//! ```text
//! U(delta) = 0                                                   delta >= delta_max
//! U(delta) = min(u_max, k (1/(delta - delta_min) - 1/(delta_max - delta_min))^2)
//!                                                                delta_min < delta < delta_max
//! U(delta) = u_max                                               delta <= delta_min (or NaN)
//! ```
//!
//! It is zero with zero slope at `delta_max` (the input switches on smoothly), strictly
//! decreasing in `delta` on `(delta_sat, delta_max)`, and grows without bound as `delta ->
//! delta_min+`; the cap `u_max` (reached at [`Potential::delta_sat`]) keeps it finite.
//!
//! Defaults: `delta_min = 0.3 m` because the system shapes already contain the UAV (0.25 m) and
//! cable radii, so `delta` is the clearance the paper reports and requires to stay >= 0.3 m
//! (section 5, Figs. 13b, 17b); `delta_max = 1.0 m` leaves a 0.7 m band in which the repulsion
//! builds up. `k = 0.02 m^3/s` gives U = 0.26 m/s at 0.5 m, 1.5 m/s at 0.4 m: at 0.4 m the
//! repulsion already exceeds the 1 m/s payload velocity limit (`limits.velocity_max`). `u_max =
//! 5 m/s` (reached at 0.358 m) keeps even one of the four payload spheres, averaged by
//! `1/|P|` in Eq. 27 (1.25 m/s), stronger than a full-speed operator command, so the
//! equilibrium clearance stays above 0.358 m and the 0.06 m left to `delta_min` absorbs
//! tracking error.

use acts_model::ParamError;

/// Parameters of [`Potential`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialParams {
    /// `k` (m^3/s): scales the FIRAS term.
    pub gain: f64,
    /// Clearance at which `U` diverges (m), `>= 0`.
    pub delta_min: f64,
    /// Clearance beyond which `U = 0` (m), `> delta_min`.
    pub delta_max: f64,
    /// Saturation of `U` (m/s), `> 0`.
    pub u_max: f64,
}

impl Default for PotentialParams {
    /// `k = 0.02`, `delta_min = 0.3`, `delta_max = 1.0`, `u_max = 5.0` (see the module doc).
    fn default() -> Self {
        Self {
            gain: 0.02,
            delta_min: 0.3,
            delta_max: 1.0,
            u_max: 5.0,
        }
    }
}

/// `U(delta)` of Fig. 4b, validated at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Potential {
    params: PotentialParams,
    /// `1 / (delta_max - delta_min)`.
    inv_band: f64,
    /// Clearance at which the FIRAS term reaches `u_max`.
    delta_sat: f64,
}

impl Potential {
    /// Checks `gain > 0`, `0 <= delta_min < delta_max`, `u_max > 0`, all finite.
    pub fn new(params: PotentialParams) -> Result<Self, ParamError> {
        let PotentialParams {
            gain,
            delta_min,
            delta_max,
            u_max,
        } = params;
        if !(gain.is_finite() && gain > 0.0) {
            return Err(ParamError::new("gain", gain));
        }
        if !(delta_min.is_finite() && delta_min >= 0.0) {
            return Err(ParamError::new("delta_min", delta_min));
        }
        if !(delta_max.is_finite() && delta_max > delta_min) {
            return Err(ParamError::new("delta_max", delta_max));
        }
        if !(u_max.is_finite() && u_max > 0.0) {
            return Err(ParamError::new("u_max", u_max));
        }
        let inv_band = 1.0 / (delta_max - delta_min);
        // Solve k (1/(d - d_min) - inv_band)^2 = u_max for d.
        let delta_sat = delta_min + 1.0 / ((u_max / gain).sqrt() + inv_band);
        Ok(Self {
            params,
            inv_band,
            delta_sat,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &PotentialParams {
        &self.params
    }

    /// `delta_max` (m): the query range of the obstacle search.
    pub fn delta_max(&self) -> f64 {
        self.params.delta_max
    }

    /// Clearance (m) at and below which `U = u_max`; slightly above `delta_min`.
    pub fn delta_sat(&self) -> f64 {
        self.delta_sat
    }

    /// `U(delta)` (m/s); `u_max` for `delta <= delta_sat` and for NaN (the cautious answer).
    pub fn value(&self, delta: f64) -> f64 {
        let p = &self.params;
        if delta >= p.delta_max {
            return 0.0;
        }
        if delta.is_nan() || delta <= self.delta_sat {
            return p.u_max;
        }
        let s = 1.0 / (delta - p.delta_min) - self.inv_band;
        (p.gain * s * s).min(p.u_max)
    }
}

impl Default for Potential {
    fn default() -> Self {
        Self::new(PotentialParams::default()).expect("default potential parameters are valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn u() -> Potential {
        Potential::default()
    }

    #[test]
    fn zero_at_and_beyond_delta_max() {
        let u = u();
        assert_eq!(u.value(1.0), 0.0);
        assert_eq!(u.value(1.5), 0.0);
        assert_eq!(u.value(1e9), 0.0);
        assert_eq!(u.value(f64::INFINITY), 0.0);
        assert!(u.value(0.999) > 0.0);
    }

    #[test]
    fn smooth_onset_at_delta_max() {
        // Zero slope at delta_max: U grows quadratically with the penetration of the band.
        let u = u();
        let h = 1e-3;
        let slope = (u.value(1.0 - h) - u.value(1.0)) / h;
        assert!(slope < 1e-4, "slope at delta_max {slope}");
    }

    #[test]
    fn default_values_match_the_documented_numbers() {
        let u = u();
        // k (1/0.2 - 1/0.7)^2 = 0.02 * 12.755 = 0.2551 m/s at 0.5 m.
        assert!((u.value(0.5) - 0.255_102).abs() < 1e-5, "{}", u.value(0.5));
        // 0.02 * (10 - 1.4286)^2 = 1.469 m/s at 0.4 m: above the 1 m/s velocity limit.
        assert!((u.value(0.4) - 1.469_388).abs() < 1e-5, "{}", u.value(0.4));
        assert!(
            (u.delta_sat() - 0.358_006).abs() < 1e-5,
            "{}",
            u.delta_sat()
        );
        assert!(u.delta_sat() > u.params().delta_min);
    }

    #[test]
    fn saturates_at_u_max_near_and_below_delta_min() {
        let u = u();
        let u_max = u.params().u_max;
        assert_eq!(u.value(0.3), u_max);
        assert_eq!(u.value(0.3 + 1e-12), u_max);
        assert_eq!(u.value(0.0), u_max);
        assert_eq!(u.value(-2.0), u_max);
        assert_eq!(u.value(f64::NEG_INFINITY), u_max);
        assert_eq!(u.value(f64::NAN), u_max);
        // Continuous at the saturation point.
        let ds = u.delta_sat();
        assert!((u.value(ds + 1e-9) - u_max).abs() < 1e-5);
    }

    #[test]
    fn grows_without_bound_toward_delta_min_when_uncapped() {
        let u = Potential::new(PotentialParams {
            u_max: 1e12,
            ..PotentialParams::default()
        })
        .unwrap();
        let mut last = 0.0;
        for e in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5] {
            let v = u.value(0.3 + e);
            assert!(v > 10.0 * last, "U({}) = {v} after {last}", 0.3 + e);
            last = v;
        }
        assert!(last > 1e7);
    }

    #[test]
    fn rejects_bad_parameters_naming_the_field() {
        let p = PotentialParams::default();
        let cases = [
            (PotentialParams { gain: 0.0, ..p }, "gain", 0.0),
            (
                PotentialParams {
                    gain: f64::NAN,
                    ..p
                },
                "gain",
                f64::NAN,
            ),
            (
                PotentialParams {
                    delta_min: -0.1,
                    ..p
                },
                "delta_min",
                -0.1,
            ),
            (
                PotentialParams {
                    delta_max: 0.3,
                    ..p
                },
                "delta_max",
                0.3,
            ),
            (
                PotentialParams {
                    delta_max: 0.2,
                    ..p
                },
                "delta_max",
                0.2,
            ),
            (PotentialParams { u_max: -1.0, ..p }, "u_max", -1.0),
            (
                PotentialParams {
                    u_max: f64::INFINITY,
                    ..p
                },
                "u_max",
                f64::INFINITY,
            ),
        ];
        for (params, field, value) in cases {
            let e = Potential::new(params).unwrap_err();
            assert_eq!(e.field, field);
            assert!(e.value == value || (e.value.is_nan() && value.is_nan()));
        }
    }

    proptest! {
        #[test]
        fn monotone_non_increasing_and_bounded(
            a in -1.0f64..2.0,
            b in -1.0f64..2.0,
            gain in 1e-3f64..1.0,
            u_max in 0.1f64..50.0,
        ) {
            let u = Potential::new(PotentialParams { gain, u_max, ..PotentialParams::default() })
                .unwrap();
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            let (ulo, uhi) = (u.value(lo), u.value(hi));
            prop_assert!(ulo >= uhi, "U({lo}) = {ulo} < U({hi}) = {uhi}");
            prop_assert!((0.0..=u_max).contains(&ulo));
            prop_assert!((0.0..=u_max).contains(&uhi));
            // Strictly decreasing inside the active, unsaturated band.
            if lo > u.delta_sat() && hi < 0.99 && hi - lo > 1e-6 {
                prop_assert!(ulo > uhi);
            }
        }
    }
}
