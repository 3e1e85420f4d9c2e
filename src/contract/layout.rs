//! Field-by-field byte layouts of the wire types, for hardware publishers in other languages
//! (Python ctypes, C structs). Offsets come from `offset_of!`, so they are the compiler's.

use serde::Serialize;

use super::messages::*;

/// One field of a wire type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FieldInfo {
    /// Field name.
    pub name: &'static str,
    /// Primitive type (`u32`, `u64`, `f64`, `[u8; 32]`).
    pub ty: &'static str,
    /// Byte offset from the start of the struct.
    pub offset: usize,
    /// Size, bytes.
    pub size: usize,
}

/// The layout of one wire type.
#[derive(Debug, Clone, Serialize)]
pub struct Layout {
    /// The Rust type name.
    pub rust_name: &'static str,
    /// The versioned wire name peers match on (`hubwatch.AccelSample.v1`).
    pub type_name: &'static str,
    /// `size_of`, bytes.
    pub size: usize,
    /// Fields in memory order.
    pub fields: Vec<FieldInfo>,
}

macro_rules! layout {
    ($t:ident { $($f:ident : $ty:tt),* $(,)? }) => {
        Layout {
            rust_name: stringify!($t),
            type_name: super::spec::type_name_of::<$t>(),
            size: size_of::<$t>(),
            fields: vec![$(FieldInfo {
                name: stringify!($f),
                ty: layout!(@ty $ty),
                offset: core::mem::offset_of!($t, $f),
                size: layout!(@size $ty),
            }),*],
        }
    };
    (@ty u32) => { "u32" };
    (@ty u64) => { "u64" };
    (@ty f64) => { "f64" };
    (@ty name) => { "[u8; 32]" };
    (@size u32) => { 4 };
    (@size u64) => { 8 };
    (@size f64) => { 8 };
    (@size name) => { PROCESS_NAME_LEN };
}

/// The layouts of every wire type, in contract order.
pub fn layouts() -> Vec<Layout> {
    vec![
        layout!(AccelSample {
            seq: u64,
            t_acq_ns: u64,
            accel_mps2: f64,
            sensor_id: u32,
            flags: u32
        }),
        layout!(SweepHeader {
            seq: u64,
            t_acq_ns: u64,
            bolt_id: u32,
            n_points: u32,
            f_start_hz: f64,
            f_stop_hz: f64,
            excitation_v: f64,
            flags: u32,
            _reserved: u32,
        }),
        layout!(ImpedancePoint {
            freq_hz: f64,
            z_re_ohm: f64,
            z_im_ohm: f64
        }),
        layout!(TipEstimate {
            seq: u64,
            source_seq: u64,
            t_acq_ns: u64,
            t_est_ns: u64,
            deflection_m: f64,
            velocity_mps: f64,
            sigma_m: f64,
            innovation_mps2: f64,
            flags: u32,
            _reserved: u32,
        }),
        layout!(BoltStatus {
            seq: u64,
            source_seq: u64,
            t_acq_ns: u64,
            t_est_ns: u64,
            bolt_id: u32,
            status: u32,
            torque_ftlb: f64,
            torque_lo_ftlb: f64,
            torque_hi_ftlb: f64,
            damping_ratio: f64,
            damage_index: f64,
            reason: u32,
            _reserved: u32,
        }),
        layout!(TipTruth {
            seq: u64,
            t_acq_ns: u64,
            deflection_m: f64,
            force_n: f64
        }),
        layout!(BoltTruth {
            seq: u64,
            source_seq: u64,
            t_acq_ns: u64,
            bolt_id: u32,
            _reserved: u32,
            torque_ftlb: f64
        }),
        layout!(ProcessStats {
            seq: u64,
            t_ns: u64,
            pid: u32,
            role: u32,
            received: u64,
            published: u64,
            dropped: u64,
            invalid: u64,
            restarts: u64,
            latency_p50_ns: u64,
            latency_p99_ns: u64,
            latency_p999_ns: u64,
            latency_max_ns: u64,
            latency_count: u64,
            name: name,
            flags: u32,
            _reserved: u32,
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::specs;

    #[test]
    fn fields_tile_each_struct_without_padding() {
        let sizes = [
            ("AccelSample", size_of::<AccelSample>()),
            ("SweepHeader", size_of::<SweepHeader>()),
            ("ImpedancePoint", size_of::<ImpedancePoint>()),
            ("TipEstimate", size_of::<TipEstimate>()),
            ("BoltStatus", size_of::<BoltStatus>()),
            ("TipTruth", size_of::<TipTruth>()),
            ("BoltTruth", size_of::<BoltTruth>()),
            ("ProcessStats", size_of::<ProcessStats>()),
        ];
        let ls = layouts();
        assert_eq!(ls.len(), sizes.len());
        for (l, (name, size)) in ls.iter().zip(sizes) {
            assert_eq!(l.rust_name, name);
            let mut next = 0;
            for f in &l.fields {
                assert_eq!(f.offset, next, "{name}.{} leaves a hole", f.name);
                next += f.size;
            }
            assert_eq!(next, size, "{name}: fields do not cover the struct");
        }
    }

    #[test]
    fn every_service_type_has_a_layout() {
        let names: Vec<&str> = layouts().iter().map(|l| l.rust_name).collect();
        for s in specs(10_000.0, 1.0) {
            let rust = s.payload.type_name.trim_start_matches("hubwatch.");
            let rust = rust.split(".v").next().unwrap_or_default();
            assert!(
                names.contains(&rust),
                "{} has no layout",
                s.payload.type_name
            );
        }
    }
}
