//! The paper's published figures that `firefront eval --compare` and `firefront report` print
//! beside ours: Table 5 of Viseras et al. (IEEE Access 2021), 3 UAVs, 100 test runs, score
//! (fire miss) All / Best / Intermediate / Worst, and the paper's training cost (§VI-B).

use firefront_sim::UavKind;

/// Paper Table 5: `(method, UAV type, [All, Best, Intermediate, Worst])`, in the paper's order.
/// The paper reports the multi-copter for VDN and MSTA only.
pub const TABLE5: [(&str, UavKind, [f64; 4]); 6] = [
    ("VDN", UavKind::FixedWing, [0.22, 0.13, 0.20, 0.43]),
    ("MSTA", UavKind::FixedWing, [0.23, 0.15, 0.23, 0.32]),
    ("INDI", UavKind::FixedWing, [0.33, 0.19, 0.31, 0.69]),
    ("JOINT", UavKind::FixedWing, [0.54, 0.40, 0.51, 0.87]),
    ("VDN", UavKind::MultiCopter, [0.27, 0.16, 0.25, 0.52]),
    ("MSTA", UavKind::MultiCopter, [0.27, 0.20, 0.27, 0.39]),
];

/// The team size of paper Table 5.
pub const TABLE5_AGENTS: usize = 3;

/// The paper's Table 5 row of a method (case-insensitive name) and UAV type.
pub fn table5(method: &str, kind: UavKind) -> Option<[f64; 4]> {
    TABLE5.iter().find(|(m, k, _)| m.eq_ignore_ascii_case(method) && *k == kind).map(|r| r.2)
}

/// The paper's training time to convergence (§VI-B, GTX 1080 Ti): MSTA trains one UAV (12 h),
/// the team methods three (60 h).
pub fn training_time(method: &str) -> &'static str {
    if method.eq_ignore_ascii_case("msta") { "≈ 12 h (1 UAV, GTX 1080 Ti)" } else { "≈ 60 h (3 UAVs, GTX 1080 Ti)" }
}
