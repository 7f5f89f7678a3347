//! CDR encoding of the acts samples, with their ros2msg schemas, for the session recording.
//!
//! Every recorded sample is a ROS 2 style message (`cdr` message encoding, `ros2msg` schema):
//! Foxglove decodes and plots any field of it, and [`decode_sample`] gives back the exact
//! `#[repr(C)]` sample (f64 bit for bit). Layout (plain CDR, little endian): the 4-byte
//! encapsulation header `00 01 00 00`, then the fields in declaration order, each primitive
//! aligned to its own size counted from the end of that header; fixed arrays carry no length.
//!
//! The field lists below are the single source of the schema, the encoder and the decoder:
//! decoding builds the struct literal, so a field added to a sample type and missing here is
//! a compile error. Values and units are those of `acts_shm_types` (SI, quaternions
//! `[w, x, y, z]`).
//!
//! The schema text is the layout: a change to any field list changes the recorded bytes, and
//! the reader refuses a channel whose schema differs from this version's (see
//! [`crate::schema::FORMAT`] for the file layout around the samples). Decoding also refuses a
//! count beyond the capacity of the arrays it counts ([`DecodeError::OutOfRange`]).

use acts_shm_types::{
    Actuation, CycleStats, GeneratorDiagnostics, HapticCommand, Header, InputStamp, MAX_INPUTS,
    MAX_UAVS, PayloadReference, PlantState, Reference, SystemState,
};

/// Package name of the message types.
pub const PACKAGE: &str = "acts_msgs";
/// CDR, little endian (XCDR1).
const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
const SEPARATOR: &str =
    "================================================================================";

/// Why a message does not decode. A decoder never panics on any input: every way bytes can be
/// wrong ends here.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("CDR decode: not a little-endian CDR message (header {header:02x?})")]
    Encapsulation { header: Vec<u8> },
    #[error("CDR decode: message ends at byte {len}, wanted {wanted}")]
    Truncated { len: usize, wanted: usize },
    #[error("CDR decode: {0} bytes left after the message")]
    Trailing(usize),
    /// A count or index field beyond the capacity of its arrays: using it would index out of
    /// bounds, so the sample is refused (no sample acts writes has one).
    #[error("CDR decode: {message}.{field} = {value}, above its capacity {max}")]
    OutOfRange {
        message: &'static str,
        field: &'static str,
        value: u64,
        max: u64,
    },
}

/// A reusable output buffer (allocates once, then only grows).
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    pub fn new() -> Self {
        Self {
            buf: Vec::with_capacity(8192),
        }
    }

    /// Starts a new message.
    pub fn begin(&mut self) {
        self.buf.clear();
        self.buf.extend_from_slice(&ENCAPSULATION);
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - ENCAPSULATION.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// Reads one message written by [`Writer`].
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Result<Self, DecodeError> {
        if buf.len() < 4 || buf[..4] != ENCAPSULATION {
            return Err(DecodeError::Encapsulation {
                header: buf[..buf.len().min(4)].to_vec(),
            });
        }
        Ok(Self { buf, pos: 4 })
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        // Primitives are aligned to their size (N is 1, 4 or 8).
        while !(self.pos - ENCAPSULATION.len()).is_multiple_of(N) {
            self.pos += 1;
        }
        let end = self.pos + N;
        let bytes = self.buf.get(self.pos..end).ok_or(DecodeError::Truncated {
            len: self.buf.len(),
            wanted: end,
        })?;
        self.pos = end;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take::<1>()?[0])
    }

    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        self.take::<8>().map(u64::from_le_bytes)
    }

    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        self.take::<8>().map(f64::from_le_bytes)
    }

    /// Fails unless every byte was read.
    pub fn finish(self) -> Result<(), DecodeError> {
        if self.pos == self.buf.len() {
            Ok(())
        } else {
            Err(DecodeError::Trailing(self.buf.len() - self.pos))
        }
    }
}

/// A type that travels in a recorded message.
pub trait Cdr: Sized {
    /// Its type in a ros2msg field line (`float64[3]`, `acts_msgs/Header`).
    fn ros_type() -> String;
    /// Appends the definitions of the message types it needs (name, field lines), once each.
    fn defs(_out: &mut Vec<(String, String)>) {}
    fn write(&self, w: &mut Writer);
    fn read(r: &mut Reader) -> Result<Self, DecodeError>;
}

macro_rules! primitive {
    ($t:ty, $ros:literal, $w:ident) => {
        impl Cdr for $t {
            fn ros_type() -> String {
                $ros.into()
            }
            fn write(&self, w: &mut Writer) {
                w.$w(*self)
            }
            fn read(r: &mut Reader) -> Result<Self, DecodeError> {
                r.$w()
            }
        }
    };
}

primitive!(u8, "uint8", u8);
primitive!(u32, "uint32", u32);
primitive!(u64, "uint64", u64);
primitive!(f64, "float64", f64);

impl<const N: usize> Cdr for [f64; N] {
    fn ros_type() -> String {
        format!("float64[{N}]")
    }
    fn write(&self, w: &mut Writer) {
        for v in self {
            w.f64(*v);
        }
    }
    fn read(r: &mut Reader) -> Result<Self, DecodeError> {
        let mut a = [0.0; N];
        for v in &mut a {
            *v = r.f64()?;
        }
        Ok(a)
    }
}

impl<const N: usize> Cdr for [u8; N] {
    fn ros_type() -> String {
        format!("uint8[{N}]")
    }
    fn write(&self, w: &mut Writer) {
        for v in self {
            w.u8(*v);
        }
    }
    fn read(r: &mut Reader) -> Result<Self, DecodeError> {
        let mut a = [0u8; N];
        for v in &mut a {
            *v = r.u8()?;
        }
        Ok(a)
    }
}

fn push_def(out: &mut Vec<(String, String)>, name: &str, fields: &str) {
    if !out.iter().any(|(n, _)| n == name) {
        out.push((name.to_string(), fields.to_string()));
    }
}

/// Per-UAV vectors `[[f64; 3]; N]`: an array of `acts_msgs/Vec3` (same bytes as 3N float64,
/// readable paths such as `uav_position[0].z`).
impl<const N: usize> Cdr for [[f64; 3]; N] {
    fn ros_type() -> String {
        format!("{PACKAGE}/Vec3[{N}]")
    }
    fn defs(out: &mut Vec<(String, String)>) {
        push_def(
            out,
            &format!("{PACKAGE}/Vec3"),
            "float64 x\nfloat64 y\nfloat64 z\n",
        );
    }
    fn write(&self, w: &mut Writer) {
        for v in self {
            v.write(w);
        }
    }
    fn read(r: &mut Reader) -> Result<Self, DecodeError> {
        let mut a = [[0.0; 3]; N];
        for v in &mut a {
            *v = <[f64; 3]>::read(r)?;
        }
        Ok(a)
    }
}

/// Per-UAV quaternions `[[f64; 4]; N]` as `acts_msgs/QuatWxyz` (w first, as in the samples).
impl<const N: usize> Cdr for [[f64; 4]; N] {
    fn ros_type() -> String {
        format!("{PACKAGE}/QuatWxyz[{N}]")
    }
    fn defs(out: &mut Vec<(String, String)>) {
        push_def(
            out,
            &format!("{PACKAGE}/QuatWxyz"),
            "float64 w\nfloat64 x\nfloat64 y\nfloat64 z\n",
        );
    }
    fn write(&self, w: &mut Writer) {
        for v in self {
            v.write(w);
        }
    }
    fn read(r: &mut Reader) -> Result<Self, DecodeError> {
        let mut a = [[0.0; 4]; N];
        for v in &mut a {
            *v = <[f64; 4]>::read(r)?;
        }
        Ok(a)
    }
}

impl Cdr for [InputStamp; MAX_INPUTS] {
    fn ros_type() -> String {
        format!("{}[{MAX_INPUTS}]", InputStamp::ros_type())
    }
    fn defs(out: &mut Vec<(String, String)>) {
        InputStamp::defs(out);
    }
    fn write(&self, w: &mut Writer) {
        for v in self {
            v.write(w);
        }
    }
    fn read(r: &mut Reader) -> Result<Self, DecodeError> {
        let mut a = [InputStamp::default(); MAX_INPUTS];
        for v in &mut a {
            *v = InputStamp::read(r)?;
        }
        Ok(a)
    }
}

macro_rules! field_name {
    ($f:ident) => {
        stringify!($f)
    };
    ($f:ident $rename:literal) => {
        $rename
    };
}

/// Refuses a count beyond the capacity `max` of the arrays it counts.
fn at_most(
    message: &'static str,
    field: &'static str,
    value: u32,
    max: usize,
) -> Result<(), DecodeError> {
    if value as usize <= max {
        Ok(())
    } else {
        Err(DecodeError::OutOfRange {
            message,
            field,
            value: value.into(),
            max: max as u64,
        })
    }
}

/// One message type: its ros2msg name and its fields in declaration order (`as "name"`
/// renames a field whose Rust name is not a valid ROS field name), then the count fields
/// (`u32`) and the capacity each must not exceed: decoding refuses a sample beyond them, so
/// no reader indexes `arr[..count]` out of bounds. Schema and bytes ignore the limits.
macro_rules! message {
    ($t:ty, $name:literal { $($f:ident $(as $rename:literal)? : $ft:ty),* $(,)? }
     $(limits { $($lf:ident <= $max:expr),* $(,)? })?) => {
        impl Cdr for $t {
            fn ros_type() -> String {
                format!("{PACKAGE}/{}", $name)
            }
            fn defs(out: &mut Vec<(String, String)>) {
                let name = Self::ros_type();
                if out.iter().any(|(n, _)| *n == name) {
                    return;
                }
                let mut text = String::new();
                $(
                    text.push_str(&<$ft as Cdr>::ros_type());
                    text.push(' ');
                    text.push_str(field_name!($f $($rename)?));
                    text.push('\n');
                )*
                out.push((name, text));
                $( <$ft as Cdr>::defs(out); )*
            }
            fn write(&self, w: &mut Writer) {
                $( <$ft as Cdr>::write(&self.$f, w); )*
            }
            fn read(r: &mut Reader) -> Result<Self, DecodeError> {
                let v = Self { $( $f: <$ft as Cdr>::read(r)?, )* };
                $($( at_most($name, stringify!($lf), v.$lf, $max)?; )*)?
                Ok(v)
            }
        }
    };
}

message!(InputStamp, "InputStamp" { seq: u64, tick: u64, publish_ns: u64 });

message!(Header, "Header" {
    seq: u64,
    tick: u64,
    publish_ns: u64,
    origin_ns: u64,
    origin_seq: u64,
    flags: u32,
    input_count: u32,
    inputs: [InputStamp; MAX_INPUTS],
} limits { input_count <= MAX_INPUTS });

message!(HapticCommand, "HapticCommand" {
    velocity: [f64; 3],
    rpy_rate: [f64; 3],
    elevation_rate: f64,
    feedback_force: [f64; 3],
    feedback_force_world: [f64; 3],
    mode: u32,
    buttons: u32,
    device_ok: u32,
    _pad as "padding": u32,
    tank_injected_j: f64,
    tank_bound_j: f64,
});

message!(GeneratorDiagnostics, "GeneratorDiagnostics" {
    human_velocity: [f64; 3],
    obstacle_velocity: [f64; 3],
    dib_velocity: [f64; 3],
    human_angular_velocity: [f64; 3],
    dib_angular_velocity: [f64; 3],
    dib_ratio_trn: f64,
    dib_ratio_rot: f64,
    dib_active_trn: u32,
    dib_active_rot: u32,
    elevation_des: [f64; 16],
    elevation_ref: [f64; 16],
    azimuth_des: [f64; 16],
    azimuth_ref: [f64; 16],
});

message!(Reference, "Reference" {
    count: u32,
    _pad as "padding": u32,
    position: [f64; 3],
    rpy: [f64; 3],
    velocity: [f64; 3],
    angular_velocity: [f64; 3],
    acceleration: [f64; 3],
    angular_acceleration: [f64; 3],
    anchor: [[f64; 3]; 16],
    anchor_velocity: [[f64; 3]; 16],
    anchor_acceleration: [[f64; 3]; 16],
    cable_direction: [[f64; 3]; 16],
    diag: GeneratorDiagnostics,
} limits { count <= MAX_UAVS });

message!(PayloadReference, "PayloadReference" {
    position: [f64; 3],
    rpy: [f64; 3],
    velocity: [f64; 3],
    angular_velocity: [f64; 3],
    acceleration: [f64; 3],
    angular_acceleration: [f64; 3],
});

message!(Actuation, "Actuation" {
    count: u32,
    tension_feasible: u32,
    holding: u32,
    _pad as "padding": u32,
    tracked: PayloadReference,
    thrust: [f64; 16],
    torque: [[f64; 3]; 16],
    tension_ref: [f64; 16],
    wrench_ref: [f64; 6],
    infeasible_count: u64,
} limits { count <= MAX_UAVS });

message!(SystemState, "SystemState" {
    payload_position: [f64; 3],
    payload_orientation: [f64; 4],
    payload_velocity: [f64; 3],
    payload_angular_velocity: [f64; 3],
    uav_position: [[f64; 3]; 16],
    uav_orientation: [[f64; 4]; 16],
    uav_velocity: [[f64; 3]; 16],
    uav_angular_velocity: [[f64; 3]; 16],
    tension: [f64; 16],
});

message!(PlantState, "PlantState" {
    count: u32,
    collision: u32,
    time_s: f64,
    measured: SystemState,
    truth: SystemState,
    disturbance_payload: [f64; 3],
    disturbance_uav: [[f64; 3]; 16],
    clearance_payload: f64,
    clearance_cable: [f64; 16],
    clearance_uav: [f64; 16],
    clearance_obstacle: [[f64; 3]; 32],
} limits { count <= MAX_UAVS });

message!(acts_shm_types::Percentiles, "Percentiles" {
    p50: f64,
    p99: f64,
    p999: f64,
    max: f64,
    count: u64,
});

message!(CycleStats, "CycleStats" {
    process: [u8; 16],
    cycles: u64,
    deadline_misses: u64,
    stale_cycles: u64,
    step_errors: u64,
    period_us: f64,
    deadline_us: f64,
    wake_lateness: acts_shm_types::Percentiles,
    compute: acts_shm_types::Percentiles,
    compute_cpu: acts_shm_types::Percentiles,
    cycle_cpu: acts_shm_types::Percentiles,
    input_age: acts_shm_types::Percentiles,
    chain_latency: acts_shm_types::Percentiles,
    rt_flags: u32,
    final_ as "is_final": u32,
});

/// One wake-up of the monitor's bare 1 kHz timer (the machine floor), CLOCK_MONOTONIC ns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FloorSample {
    pub seq: u64,
    pub release_ns: u64,
    pub lateness_ns: u64,
}

message!(FloorSample, "MachineFloor" { seq: u64, release_ns: u64, lateness_ns: u64 });

/// A sample as recorded: its header (stamps) and its payload.
pub struct SampleMsg<'a, T>(pub &'a Header, pub &'a T);

/// Name of the recorded message type of `T` (ROS 2 form `acts_msgs/msg/PlantStateSample`).
pub fn sample_schema_name<T: Cdr>() -> String {
    let t = T::ros_type();
    let short = t.rsplit('/').next().unwrap_or(&t);
    format!("{PACKAGE}/msg/{short}Sample")
}

fn schema_text(root_fields: &str, defs: &[(String, String)]) -> String {
    let mut s = root_fields.to_string();
    for (name, fields) in defs {
        s.push_str(SEPARATOR);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(fields);
    }
    s
}

/// ros2msg schema of a recorded sample of `T`: `Header header` and `T data`.
pub fn sample_schema<T: Cdr>() -> String {
    let mut defs = Vec::new();
    Header::defs(&mut defs);
    T::defs(&mut defs);
    let root = format!("{} header\n{} data\n", Header::ros_type(), T::ros_type());
    schema_text(&root, &defs)
}

/// Name and ros2msg schema of a message that is recorded on its own (no header).
pub fn message_schema<T: Cdr>() -> (String, String) {
    let mut defs = Vec::new();
    T::defs(&mut defs);
    let t = T::ros_type();
    let short = t.rsplit('/').next().unwrap_or(&t).to_string();
    let (_, root) = defs.remove(0);
    (format!("{PACKAGE}/msg/{short}"), schema_text(&root, &defs))
}

/// Encodes a sample with its header into `w`.
pub fn encode_sample<T: Cdr>(w: &mut Writer, header: &Header, data: &T) {
    w.begin();
    header.write(w);
    data.write(w);
}

/// Encodes a message recorded on its own.
pub fn encode<T: Cdr>(w: &mut Writer, data: &T) {
    w.begin();
    data.write(w);
}

pub fn decode_sample<T: Cdr>(bytes: &[u8]) -> Result<(Header, T), DecodeError> {
    let mut r = Reader::new(bytes)?;
    let h = Header::read(&mut r)?;
    let d = T::read(&mut r)?;
    r.finish()?;
    Ok((h, d))
}

pub fn decode<T: Cdr>(bytes: &[u8]) -> Result<T, DecodeError> {
    let mut r = Reader::new(bytes)?;
    let d = T::read(&mut r)?;
    r.finish()?;
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        let mut h = Header {
            seq: 41,
            tick: 1234,
            publish_ns: 987_654_321_012,
            origin_ns: 5,
            origin_seq: 6,
            flags: 3,
            input_count: 2,
            ..Default::default()
        };
        h.inputs[1] = InputStamp {
            seq: 7,
            tick: 8,
            publish_ns: 9,
        };
        h
    }

    #[test]
    fn plant_state_round_trips_bit_for_bit() {
        let mut s = PlantState {
            count: 8,
            collision: 1,
            time_s: 1.234,
            clearance_payload: f64::MAX,
            ..Default::default()
        };
        s.truth.payload_position = [0.1, -0.2, 4.0];
        s.truth.payload_orientation = [1.0, 0.0, 0.0, 0.0];
        s.truth.uav_orientation[7] = [0.5, -0.5, 0.5, -0.5];
        s.measured.tension[3] = 2.875_000_000_000_001;
        s.disturbance_uav[15] = [2.0, 0.0, -1e-300];
        s.clearance_cable[0] = f64::MIN_POSITIVE;
        let mut w = Writer::new();
        encode_sample(&mut w, &header(), &s);
        let (h, back) = decode_sample::<PlantState>(w.bytes()).unwrap();
        assert_eq!(h, header());
        assert_eq!(back, s);
        // 4 header bytes, the Header (5 u64 + 2 u32 + 4 stamps of 3 u64 = 144 bytes), then the
        // payload: after its two u32 PlantState is all 8-byte fields, as in its repr(C) layout.
        assert_eq!(core::mem::size_of::<Header>(), 144);
        assert_eq!(
            w.bytes().len(),
            4 + 144 + core::mem::size_of::<PlantState>()
        );
    }

    #[test]
    fn every_sample_type_round_trips() {
        let mut w = Writer::new();
        let mut r = Reference {
            count: 8,
            ..Default::default()
        };
        r.diag.dib_ratio_trn = 0.91;
        r.diag.dib_active_trn = 1;
        r.anchor[2] = [1.0, 2.0, 3.0];
        encode_sample(&mut w, &header(), &r);
        assert_eq!(decode_sample::<Reference>(w.bytes()).unwrap().1, r);

        let c = HapticCommand {
            velocity: [0.1, 0.0, -0.1],
            elevation_rate: 0.1,
            feedback_force: [1.0, 2.0, 3.0],
            device_ok: 1,
            ..Default::default()
        };
        encode_sample(&mut w, &header(), &c);
        assert_eq!(decode_sample::<HapticCommand>(w.bytes()).unwrap().1, c);

        let mut a = Actuation {
            count: 8,
            infeasible_count: 3,
            ..Default::default()
        };
        a.thrust[7] = 9.5;
        encode_sample(&mut w, &header(), &a);
        assert_eq!(decode_sample::<Actuation>(w.bytes()).unwrap().1, a);

        let mut st = CycleStats {
            cycles: 20_000,
            final_: 1,
            ..Default::default()
        };
        st.set_process_name("controller");
        st.compute.p99 = 41.5;
        encode_sample(&mut w, &header(), &st);
        let back = decode_sample::<CycleStats>(w.bytes()).unwrap().1;
        assert_eq!(back, st);
        assert_eq!(back.process_name(), "controller");

        let f = FloorSample {
            seq: 1,
            release_ns: 2,
            lateness_ns: 3,
        };
        encode(&mut w, &f);
        assert_eq!(decode::<FloorSample>(w.bytes()).unwrap(), f);
    }

    #[test]
    fn truncated_or_foreign_bytes_are_errors_not_panics() {
        let mut w = Writer::new();
        encode_sample(&mut w, &header(), &HapticCommand::default());
        let b = w.bytes();
        assert!(decode_sample::<HapticCommand>(&b[..b.len() - 1]).is_err());
        assert!(decode_sample::<HapticCommand>(&[]).is_err());
        assert!(decode_sample::<HapticCommand>(&[0, 0, 0, 0, 1, 2]).is_err());
        // Trailing bytes: a message of another type.
        assert!(decode_sample::<InputStamp>(b).is_err());
    }

    #[test]
    fn counts_beyond_the_arrays_are_refused_not_indexed() {
        let mut w = Writer::new();
        let max = MAX_UAVS as u32;
        encode_sample(
            &mut w,
            &header(),
            &PlantState {
                count: max,
                ..Default::default()
            },
        );
        assert!(decode_sample::<PlantState>(w.bytes()).is_ok());
        for count in [max + 1, u32::MAX] {
            encode_sample(
                &mut w,
                &header(),
                &PlantState {
                    count,
                    ..Default::default()
                },
            );
            assert_eq!(
                decode_sample::<PlantState>(w.bytes()),
                Err(DecodeError::OutOfRange {
                    message: "PlantState",
                    field: "count",
                    value: count.into(),
                    max: MAX_UAVS as u64,
                })
            );
            encode_sample(
                &mut w,
                &header(),
                &Reference {
                    count,
                    ..Default::default()
                },
            );
            assert!(decode_sample::<Reference>(w.bytes()).is_err());
            encode_sample(
                &mut w,
                &header(),
                &Actuation {
                    count,
                    ..Default::default()
                },
            );
            assert!(decode_sample::<Actuation>(w.bytes()).is_err());
        }
        let h = Header {
            input_count: MAX_INPUTS as u32 + 1,
            ..header()
        };
        encode_sample(&mut w, &h, &HapticCommand::default());
        let e = decode_sample::<HapticCommand>(w.bytes()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "CDR decode: Header.input_count = 5, above its capacity 4"
        );
    }

    #[test]
    fn schema_lists_every_field_and_nested_type_once() {
        let s = sample_schema::<PlantState>();
        assert!(s.starts_with("acts_msgs/Header header\nacts_msgs/PlantState data\n"));
        for def in [
            "Header",
            "InputStamp",
            "PlantState",
            "SystemState",
            "Vec3",
            "QuatWxyz",
        ] {
            assert_eq!(
                s.matches(&format!("\nMSG: acts_msgs/{def}\n")).count(),
                1,
                "{def} in\n{s}"
            );
        }
        assert!(s.contains("\nacts_msgs/QuatWxyz[16] uav_orientation\n"));
        assert!(s.contains("\nfloat64[16] clearance_cable\n"));
        assert_eq!(
            sample_schema_name::<PlantState>(),
            "acts_msgs/msg/PlantStateSample"
        );
        let c = sample_schema::<CycleStats>();
        assert!(c.contains("\nuint32 is_final\n") && !c.contains("final_"));
        let (name, f) = message_schema::<FloorSample>();
        assert_eq!(name, "acts_msgs/msg/MachineFloor");
        assert_eq!(f, "uint64 seq\nuint64 release_ns\nuint64 lateness_ns\n");
        // Every field line is `type name` with a ROS-valid name.
        for line in s.lines().chain(c.lines()) {
            if line.starts_with('=') || line.starts_with("MSG: ") {
                continue;
            }
            let name = line.split(' ').nth(1).unwrap();
            assert!(
                name.chars().next().unwrap().is_ascii_lowercase()
                    && !name.ends_with('_')
                    && name
                        .chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'),
                "{line}"
            );
        }
    }
}
