//! The built-in presets: partial configurations over the defaults.

/// Every preset: name, one-line description, TOML text.
pub const PRESETS: &[(&str, &str, &str)] = &[
    (
        "thesis-efficiency",
        "E2 base: 4 robots of the pool, prey appearing at 0.006/s, 2400 s, Variable Delta Rule",
        include_str!("presets/thesis-efficiency.toml"),
    ),
    (
        "thesis-control",
        "E2 control: as thesis-efficiency with a constant leaving probability of 1",
        include_str!("presets/thesis-control.toml"),
    ),
    (
        "thesis-vdr",
        "E1: 4 robots, 8 prey placed at the start and none added, Variable Delta Rule",
        include_str!("presets/thesis-vdr.toml"),
    ),
    (
        "thesis-fdr",
        "E1: 4 robots, 8 prey placed at the start and none added, Fixed Delta Rule",
        include_str!("presets/thesis-fdr.toml"),
    ),
    (
        "thesis-time-to-find",
        "E0 trial: 1 robot searching for 1 prey with no timeout, until its gripper closes on it",
        include_str!("presets/thesis-time-to-find.toml"),
    ),
    (
        "change-rate-up",
        "A changing environment: as thesis-efficiency for 7200 s, prey at 0.006/s, then 0.02/s from 2400 s",
        include_str!("presets/change-rate-up.toml"),
    ),
    (
        "change-rate-down",
        "A changing environment: as thesis-efficiency for 7200 s, prey at 0.02/s, then 0.002/s from 2400 s",
        include_str!("presets/change-rate-down.toml"),
    ),
    (
        "moving-patch",
        "A changing environment: as thesis-efficiency for 7200 s, prey 6 times denser in a 60° sector that turns at 0.05°/s",
        include_str!("presets/moving-patch.toml"),
    ),
];

/// The names of the presets.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.0).collect()
}

/// The TOML text of a preset.
pub fn text(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|p| p.0 == name).map(|p| p.2)
}
