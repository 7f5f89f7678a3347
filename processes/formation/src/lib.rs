//! Formation checks and a formation maker (`acts-formation`): is a `[system.formation]` block
//! well posed for the payload it carries, and a well-conditioned block for `m` cables.
//!
//! Conventions: the nominal pose (payload at rest, level, at the origin), so the payload frame
//! is the world frame; SI units, angles in degrees in what is printed. Cable `i` runs from the
//! attachment point `b_i` to the anchor `a_i = b_i + rho_i n_i`, `n_i` from its elevation and
//! azimuth (Eq. 26); the UAV's centre is `a_i - P_offset` (level UAV). The wrench matrix is
//! `A = [n_i; b_i x n_i]` (Eq. 21), the tension distribution that of section 4.3.1 (Eqs. 38-42)
//! within `[limits.tension_min, limits.tension_max]`, holding the payload's weight.

use acts_config::Config;
use acts_model::tension::{TensionDistributor, TensionParams};
use acts_model::{GRAVITY, MAX_CABLES, direction_from_angles, wrench_matrix};
use nalgebra::{DMatrix, Vector3, Vector6};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::Segment;

/// Fewest and most cables `make` builds.
pub const MAKE_CABLES: std::ops::RangeInclusive<usize> = 6..=16;

/// The largest external wrench component along one axis, both signs (N or N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisReach {
    pub positive: f64,
    pub negative: f64,
}

/// What `check` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationCheck {
    pub cables: usize,
    /// Condition number of the wrench matrix (largest over smallest singular value); infinite
    /// when the cables cannot produce every wrench.
    pub condition_number: f64,
    /// Smallest distance between two UAV centres (m) and the pair.
    pub uav_distance: (f64, usize, usize),
    /// Smallest distance between two cables (segments, m) and the pair.
    pub cable_distance: (f64, usize, usize),
    /// Tensions that hold the payload's weight at rest (N): smallest and largest; None if the
    /// weight itself is beyond the tension bounds.
    pub hover_tensions: Option<(f64, f64)>,
    /// The largest external force along x, y, z (N) and torque about x, y, z (N m) the
    /// distribution holds, on top of the weight, before a tension reaches a bound (beyond it a
    /// cable sits on `tension_min` and goes slack at the first lag, or on `tension_max`).
    pub force: [AxisReach; 3],
    pub torque: [AxisReach; 3],
    /// Common elevation offsets (deg) within `[limits.elevation_*]` for which the weight is
    /// still held within the tension bounds: the squeeze (+) and opening (-) range.
    pub elevation_range_deg: Option<(f64, f64)>,
}

/// Why a check could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FormationError {
    #[error("{0}")]
    Config(#[from] acts_config::ConfigError),
    #[error("cable {0} has a degenerate direction")]
    Degenerate(usize),
    #[error("--cables {0}: make builds {min}..={max} cables", min = MAKE_CABLES.start(), max = MAKE_CABLES.end())]
    CableCount(usize),
    #[error(
        "no layout of {m} cables of {length} m meets the requirements (condition number, cable and UAV gaps): {hint}"
    )]
    NoLayout { m: usize, length: f64, hint: String },
    #[error("--{field} {value}: {why}")]
    Argument {
        field: &'static str,
        value: f64,
        why: &'static str,
    },
}

/// The formation of `cfg` at the nominal pose.
struct Nominal {
    m: usize,
    b: Vec<Vector3<f64>>,
    rho: Vec<f64>,
    elevation: Vec<f64>,
    azimuth: Vec<f64>,
    offset: Vector3<f64>,
    weight: f64,
    t_min: f64,
    t_max: f64,
    eta_limits: (f64, f64),
}

impl Nominal {
    fn of(cfg: &Config) -> Self {
        let f = &cfg.system.formation;
        let m = f.count();
        Self {
            m,
            b: f.attachments.iter().map(|a| Vector3::from(*a)).collect(),
            rho: (0..m).map(|i| f.cable_length_of(i)).collect(),
            elevation: (0..m).map(|i| f.elevation_of(i)).collect(),
            azimuth: (0..m).map(|i| f.azimuth_of(i)).collect(),
            offset: Vector3::from(cfg.system.uav.anchor_offset),
            weight: cfg.system.payload.mass * GRAVITY,
            t_min: cfg.limits.tension_min,
            t_max: cfg.limits.tension_max,
            eta_limits: (
                cfg.limits.elevation_min_deg.to_radians(),
                cfg.limits.elevation_max_deg.to_radians(),
            ),
        }
    }

    fn directions(&self, squeeze: f64) -> Vec<Vector3<f64>> {
        (0..self.m)
            .map(|i| direction_from_angles(self.elevation[i] + squeeze, self.azimuth[i]))
            .collect()
    }

    fn anchors(&self, n: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        (0..self.m)
            .map(|i| self.b[i] + n[i] * self.rho[i])
            .collect()
    }
}

/// Holds the weight plus an external wrench `ext` within the tension bounds?
struct Feasibility {
    solver: TensionDistributor,
}

impl Feasibility {
    fn new(nom: &Nominal) -> Self {
        let params = TensionParams::uniform(nom.m, nom.t_min, nom.t_max);
        Self {
            solver: TensionDistributor::new(params).expect("validated tension limits"),
        }
    }

    /// The tensions for `ext` on top of the weight, if they exist within the bounds.
    fn tensions(
        &mut self,
        nom: &Nominal,
        n: &[Vector3<f64>],
        ext: &Vector6<f64>,
    ) -> Result<Option<Vec<f64>>, FormationError> {
        let a = wrench_matrix(n, &nom.b).map_err(|_| FormationError::Degenerate(0))?;
        // The cables carry the weight and cancel the external wrench.
        let w = Vector6::new(0.0, 0.0, nom.weight, 0.0, 0.0, 0.0) - ext;
        Ok(self
            .solver
            .solve_exact(&a, &w)
            .ok()
            .map(|t| t.as_slice()[..nom.m].to_vec()))
    }

    /// Whether `ext` on top of the weight is held with every tension off its bounds.
    fn inside(
        &mut self,
        nom: &Nominal,
        n: &[Vector3<f64>],
        ext: &Vector6<f64>,
    ) -> Result<bool, FormationError> {
        const OFF: f64 = 1e-6;
        Ok(self.tensions(nom, n, ext)?.is_some_and(|t| {
            t.iter()
                .all(|&ti| ti > nom.t_min + OFF && ti < nom.t_max - OFF)
        }))
    }

    /// The largest `k` in [0, cap] with `k * dir` held and no tension at a bound (bisection to
    /// 1e-4 of cap).
    fn reach(
        &mut self,
        nom: &Nominal,
        n: &[Vector3<f64>],
        dir: &Vector6<f64>,
        cap: f64,
    ) -> Result<f64, FormationError> {
        if !self.inside(nom, n, &Vector6::zeros())? {
            return Ok(0.0);
        }
        if self.inside(nom, n, &(dir * cap))? {
            return Ok(cap);
        }
        let (mut lo, mut hi) = (0.0, cap);
        while hi - lo > 1e-4 * cap {
            let mid = 0.5 * (lo + hi);
            if self.inside(nom, n, &(dir * mid))? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }
}

/// Distance between cable segments `i` and `j`.
fn segment_distance(b: &[Vector3<f64>], a: &[Vector3<f64>], i: usize, j: usize) -> f64 {
    let seg = |k: usize| Segment::new(Vector::from(b[k]), Vector::from(a[k]));
    // Segment-segment is supported by parry's dispatcher; NaN would flag it if it were not.
    query::distance(&Pose::IDENTITY, &seg(i), &Pose::IDENTITY, &seg(j))
        .map(|r| r.distance)
        .unwrap_or(f64::NAN)
}

fn closest_pair(m: usize, d: impl Fn(usize, usize) -> f64) -> (f64, usize, usize) {
    let mut best = (f64::INFINITY, 0, 0);
    for i in 0..m {
        for j in i + 1..m {
            let dij = d(i, j);
            if dij < best.0 {
                best = (dij, i, j);
            }
        }
    }
    best
}

/// Condition number of a 6 x m matrix from its singular values.
fn condition_number(a: &DMatrix<f64>) -> f64 {
    let s = a.clone().svd(false, false).singular_values;
    let (max, min) = (s.max(), s.min());
    if min > 1e-12 * max.max(1e-300) {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Checks the formation of `cfg` (validated) at its nominal pose.
pub fn check(cfg: &Config) -> Result<FormationCheck, FormationError> {
    let nom = Nominal::of(cfg);
    let m = nom.m;
    let n = nom.directions(0.0);
    let anchors = nom.anchors(&n);
    let a = wrench_matrix(&n, &nom.b).map_err(|_| FormationError::Degenerate(0))?;
    let a_dyn = DMatrix::from_fn(6, m, |r, c| a[(r, c)]);
    let uav: Vec<Vector3<f64>> = anchors.iter().map(|x| x - nom.offset).collect();
    let mut feas = Feasibility::new(&nom);
    let hover = feas.tensions(&nom, &n, &Vector6::zeros())?.map(|t| {
        (
            t.iter().cloned().fold(f64::INFINITY, f64::min),
            t.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        )
    });
    // No more than every cable at its maximum could hold.
    let cap_f = nom.t_max * m as f64;
    let arm = nom.b.iter().map(|b| b.norm()).fold(0.0, f64::max).max(1e-3);
    let cap_t = cap_f * arm;
    let mut force = [AxisReach {
        positive: 0.0,
        negative: 0.0,
    }; 3];
    let mut torque = force;
    for k in 0..3 {
        let mut e = Vector6::zeros();
        e[k] = 1.0;
        force[k] = AxisReach {
            positive: feas.reach(&nom, &n, &e, cap_f)?,
            negative: feas.reach(&nom, &n, &-e, cap_f)?,
        };
        let mut e = Vector6::zeros();
        e[3 + k] = 1.0;
        torque[k] = AxisReach {
            positive: feas.reach(&nom, &n, &e, cap_t)?,
            negative: feas.reach(&nom, &n, &-e, cap_t)?,
        };
    }
    Ok(FormationCheck {
        cables: m,
        condition_number: condition_number(&a_dyn),
        uav_distance: closest_pair(m, |i, j| (uav[i] - uav[j]).norm()),
        cable_distance: closest_pair(m, |i, j| segment_distance(&nom.b, &anchors, i, j)),
        hover_tensions: hover,
        force,
        torque,
        elevation_range_deg: elevation_range(&nom, &mut feas)?,
    })
}

/// The common elevation offsets, in 0.5 deg steps from the formation's, that keep every
/// elevation within the limits and the weight held.
fn elevation_range(
    nom: &Nominal,
    feas: &mut Feasibility,
) -> Result<Option<(f64, f64)>, FormationError> {
    let step = 0.5f64.to_radians();
    let within = |s: f64| {
        nom.elevation
            .iter()
            .all(|e| e + s >= nom.eta_limits.0 - 1e-12 && e + s <= nom.eta_limits.1 + 1e-12)
    };
    let mut held = |s: f64| -> Result<bool, FormationError> {
        Ok(within(s)
            && feas
                .tensions(nom, &nom.directions(s), &Vector6::zeros())?
                .is_some())
    };
    if !held(0.0)? {
        return Ok(None);
    }
    let (mut up, mut down) = (0.0, 0.0);
    while held(up + step)? {
        up += step;
    }
    while held(down - step)? {
        down -= step;
    }
    Ok(Some((down.to_degrees(), up.to_degrees())))
}

/// A formation block for `m` cables.
#[derive(Debug, Clone, PartialEq)]
pub struct Made {
    pub attachments: Vec<[f64; 3]>,
    pub cable_length: f64,
    pub elevation_deg: Vec<f64>,
    pub azimuth_deg: Vec<f64>,
}

/// What a made formation must give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Requirements {
    /// Largest wrench-matrix condition number.
    pub condition_max: f64,
    /// Smallest distance between two cables (m).
    pub cable_gap_min: f64,
    /// Smallest distance between two UAV centres (m).
    pub uav_gap_min: f64,
}

impl Requirements {
    /// For the UAVs of `cfg`: condition number below 20, cables 1 cm apart, UAV centres three
    /// UAV radii apart (a UAV's width of air between two).
    pub fn of(cfg: &Config) -> Self {
        Self {
            condition_max: 20.0,
            cable_gap_min: 0.01,
            uav_gap_min: 3.0 * cfg.system.uav.radius,
        }
    }

    fn met_by(&self, c: &FormationCheck) -> bool {
        c.condition_number < self.condition_max
            && c.cable_distance.0 >= self.cable_gap_min
            && c.uav_distance.0 >= self.uav_gap_min
            && c.hover_tensions.is_some()
    }
}

/// Attachment offsets from the cable's azimuth (deg) and elevation half-splits (deg) that
/// `make` tries, in order of preference: a large offset decouples yaw and lateral forces from
/// tilt; a small split keeps the cables' elevations alike.
const OFFSETS_DEG: [f64; 5] = [35.0, 30.0, 25.0, 20.0, 15.0];
const SPLITS_DEG: [f64; 4] = [2.0, 3.0, 4.0, 5.0];

/// One layout: azimuths `360/m` apart; each attachment on the payload's top face, on a circle
/// 2 cm inside its smaller half extent, `offset` deg off its cable's azimuth, alternately ahead
/// and behind (radial cables give no yaw torque); elevations alternately `split` deg below and
/// above `elevation`, so cables that cross seen from above pass apart.
fn layout(m: usize, length: f64, elevation: f64, offset: f64, split: f64, cfg: &Config) -> Made {
    let size = cfg.system.payload.size;
    let h = 0.5 * size[0].min(size[1]);
    let radius = (h - 0.02).max(0.5 * h);
    let top = 0.5 * size[2];
    let spacing = 360.0 / m as f64;
    let round = |v: f64| (v * 1e4).round() / 1e4;
    let mut made = Made {
        attachments: Vec::with_capacity(m),
        cable_length: length,
        elevation_deg: Vec::with_capacity(m),
        azimuth_deg: Vec::with_capacity(m),
    };
    for i in 0..m {
        let az = spacing * i as f64;
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        let th = (az + sign * offset).to_radians();
        made.attachments
            .push([round(radius * th.cos()), round(radius * th.sin()), top]);
        made.azimuth_deg.push(round(az));
        made.elevation_deg.push(elevation - sign * split);
    }
    made
}

/// Builds a formation for `m` cables (6..=16) of length `length` at nominal elevation
/// `elevation_deg` for the payload, UAVs and limits of `cfg`: the first layout (see
/// [`layout`], offsets and splits in order of preference) that meets [`Requirements::of`]
/// `cfg`, with its check. Fails naming the shortest cable length that would work when none
/// does at `length`.
pub fn make(
    cfg: &Config,
    m: usize,
    length: f64,
    elevation_deg: f64,
) -> Result<(Made, FormationCheck), FormationError> {
    if !MAKE_CABLES.contains(&m) || m > MAX_CABLES {
        return Err(FormationError::CableCount(m));
    }
    if !(length > 0.0 && length <= MAX_LENGTH) {
        return Err(FormationError::Argument {
            field: "length",
            value: length,
            why: "must be a cable length in (0, 20] m",
        });
    }
    let (lo, hi) = (cfg.limits.elevation_min_deg, cfg.limits.elevation_max_deg);
    let split_max = SPLITS_DEG[SPLITS_DEG.len() - 1];
    if !(elevation_deg - split_max >= lo && elevation_deg + split_max <= hi) {
        return Err(FormationError::Argument {
            field: "elevation",
            value: elevation_deg,
            why: "must leave 5 deg to the elevation limits (limits.elevation_min_deg, _max_deg)",
        });
    }
    let req = Requirements::of(cfg);
    if let Some(found) = first_layout(cfg, m, length, elevation_deg, &req)? {
        return Ok(found);
    }
    // Longer cables spread the UAVs: the shortest that works, as a hint.
    let mut l = (length * 10.0).ceil() / 10.0 + 0.1;
    while l <= MAX_LENGTH {
        if first_layout(cfg, m, l, elevation_deg, &req)?.is_some() {
            return Err(FormationError::NoLayout {
                m,
                length,
                hint: format!("--length {l:.1} works"),
            });
        }
        l += 0.1;
    }
    Err(FormationError::NoLayout {
        m,
        length,
        hint: "no cable length up to 20 m works; try another --elevation".into(),
    })
}

/// Longest cable `make` builds (m).
pub const MAX_LENGTH: f64 = 20.0;

fn first_layout(
    cfg: &Config,
    m: usize,
    length: f64,
    elevation: f64,
    req: &Requirements,
) -> Result<Option<(Made, FormationCheck)>, FormationError> {
    for offset in OFFSETS_DEG {
        for split in SPLITS_DEG {
            let made = layout(m, length, elevation, offset, split, cfg);
            let mut c = cfg.clone();
            made.apply_to(&mut c);
            let checked = check(&c)?;
            if req.met_by(&checked) {
                return Ok(Some((made, checked)));
            }
        }
    }
    Ok(None)
}

impl Made {
    /// Puts this formation into `cfg`.
    pub fn apply_to(&self, cfg: &mut Config) {
        let f = &mut cfg.system.formation;
        f.attachments = self.attachments.clone();
        f.cable_length = vec![self.cable_length];
        f.elevation_deg = self.elevation_deg.clone();
        f.azimuth_deg = self.azimuth_deg.clone();
    }

    /// The `[system.formation]` block, as TOML.
    pub fn to_toml(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let pts = self
            .attachments
            .iter()
            .map(|a| format!("  [{:?}, {:?}, {:?}],", a[0], a[1], a[2]))
            .collect::<Vec<_>>()
            .join("\n");
        format!(
            "[system.formation]\nattachments = [\n{pts}\n]\ncable_length = [{:?}]\nelevation_deg = [{}]\nazimuth_deg = [{}]\n",
            self.cable_length,
            list(&self.elevation_deg),
            list(&self.azimuth_deg)
        )
    }
}

impl FormationCheck {
    /// The report `check` prints.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let axes = ["x", "y", "z"];
        s.push_str(&format!("cables                       {}\n", self.cables));
        s.push_str(&format!(
            "wrench matrix condition      {:.1}{}\n",
            self.condition_number,
            if self.condition_number.is_finite() {
                ""
            } else {
                "  (the cables cannot produce every wrench)"
            }
        ));
        let (d, i, j) = self.uav_distance;
        s.push_str(&format!(
            "closest UAVs                 {d:.3} m (UAVs {i} and {j}, centres)\n"
        ));
        let (d, i, j) = self.cable_distance;
        s.push_str(&format!(
            "closest cables               {d:.3} m (cables {i} and {j})\n"
        ));
        match self.hover_tensions {
            Some((lo, hi)) => s.push_str(&format!(
                "tensions at rest             {lo:.2} .. {hi:.2} N\n"
            )),
            None => s.push_str("tensions at rest             none within the tension limits\n"),
        }
        s.push_str("largest wrench held on top of the weight (before a tension bound):\n");
        for k in 0..3 {
            s.push_str(&format!(
                "  force  {}  +{:.2} / -{:.2} N     torque {}  +{:.3} / -{:.3} N m\n",
                axes[k],
                self.force[k].positive,
                self.force[k].negative,
                axes[k],
                self.torque[k].positive,
                self.torque[k].negative
            ));
        }
        match self.elevation_range_deg {
            Some((lo, hi)) => s.push_str(&format!(
                "feasible elevation offsets   {lo:+.1} .. {hi:+.1} deg (common to all cables)\n"
            )),
            None => s.push_str("feasible elevation offsets   none\n"),
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_formation_checks_as_its_comments_say() {
        // The default formation's comments: condition number 8.8, UAVs >= 1.06 m apart,
        // crossing cables >= 1.4 cm apart, 7.4 N lateral before the 0.1 N bound.
        let c = check(&Config::default()).unwrap();
        assert_eq!(c.cables, 8);
        assert!(
            (c.condition_number - 8.8).abs() < 0.05,
            "{}",
            c.condition_number
        );
        assert!(c.uav_distance.0 >= 1.06 - 1e-3, "{:?}", c.uav_distance);
        assert!(c.cable_distance.0 >= 0.0135, "{:?}", c.cable_distance);
        let lateral = c.force[0].positive.min(c.force[1].positive);
        assert!((lateral - 7.4).abs() < 0.2, "lateral reach {lateral} N");
        let (lo, hi) = c.hover_tensions.unwrap();
        assert!(lo > 0.1 && hi < 10.0);
        // Lifting needs no cable: held up to the weight and beyond; pulling down is bounded by
        // the 10 N maximum on 8 cables.
        assert!(c.force[2].positive >= 1.5 * GRAVITY - 0.1 * 8.0 - 0.05);
        assert!(c.force[2].negative < 8.0 * 10.0);
        let (down, up) = c.elevation_range_deg.unwrap();
        assert!(down < 0.0 && up > 0.0, "{down} .. {up}");
    }

    #[test]
    fn radial_cables_are_flagged_as_unable_to_hold_a_yaw_torque() {
        // Every attachment on its cable's azimuth: (b_i x n_i)_z = 0, no yaw torque at all.
        let mut cfg = Config::default();
        let f = &mut cfg.system.formation;
        for (i, a) in f.attachments.iter_mut().enumerate() {
            let th = (45.0 * i as f64).to_radians();
            *a = [0.28 * th.cos(), 0.28 * th.sin(), 0.1];
        }
        let c = check(&cfg).unwrap();
        assert!(c.condition_number > 1e6, "{}", c.condition_number);
        assert!(c.torque[2].positive < 1e-2 && c.torque[2].negative < 1e-2);
    }

    #[test]
    fn made_formations_meet_the_requirements_for_every_cable_count() {
        let cfg = Config::default();
        let req = Requirements::of(&cfg);
        for m in MAKE_CABLES {
            let (made, c) = match make(&cfg, m, 2.0, 40.0) {
                Ok(found) => found,
                // Too many UAVs for 2 m cables: the hint's length must work.
                Err(FormationError::NoLayout { hint, .. }) => {
                    let l: f64 = hint
                        .strip_prefix("--length ")
                        .and_then(|h| h.split_whitespace().next())
                        .and_then(|v| v.parse().ok())
                        .unwrap_or_else(|| panic!("m = {m}: hint {hint:?}"));
                    make(&cfg, m, l, 40.0).unwrap_or_else(|e| panic!("m = {m}, {l} m: {e}"))
                }
                Err(e) => panic!("m = {m}: {e}"),
            };
            assert_eq!(c.cables, m);
            assert!(req.met_by(&c), "m = {m}: {c:?}");
            // The printed block is that formation, and checks the same.
            let mut text = made.to_toml();
            text.push_str("[limits]\ntension_min = 0.1\n");
            let back = Config::parse(&text).expect("the made block parses");
            assert_eq!(check(&back).unwrap(), c, "m = {m}");
            for k in 0..3 {
                assert!(
                    c.force[k].positive > 0.5 && c.force[k].negative > 0.5,
                    "m {m} f{k}"
                );
                assert!(
                    c.torque[k].positive > 0.05 && c.torque[k].negative > 0.05,
                    "m {m} t{k}"
                );
            }
        }
    }

    #[test]
    fn make_refuses_what_it_cannot_build() {
        let cfg = Config::default();
        assert!(matches!(
            make(&cfg, 5, 2.0, 40.0),
            Err(FormationError::CableCount(5))
        ));
        assert!(matches!(
            make(&cfg, 17, 2.0, 40.0),
            Err(FormationError::CableCount(17))
        ));
        let e = make(&cfg, 8, -1.0, 40.0).unwrap_err();
        assert!(e.to_string().contains("--length -1"), "{e}");
        let e = make(&cfg, 8, 2.0, 68.0).unwrap_err();
        assert!(e.to_string().contains("--elevation 68"), "{e}");
    }

    #[test]
    fn the_made_block_for_eight_cables_is_the_default_formation() {
        let cfg = Config::default();
        let (made, _) = make(&cfg, 8, 2.0, 40.0).unwrap();
        let mut back = cfg.clone();
        made.apply_to(&mut back);
        let (a, b) = (&back.system.formation, &cfg.system.formation);
        assert_eq!(a.azimuth_deg, b.azimuth_deg);
        assert_eq!(a.elevation_deg, b.elevation_deg);
        for (p, q) in a.attachments.iter().zip(&b.attachments) {
            for k in 0..3 {
                assert!((p[k] - q[k]).abs() < 1e-4, "{p:?} vs {q:?}");
            }
        }
    }
}
