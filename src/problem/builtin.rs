//! Problem files compiled into the binary, so that it runs with no files at hand.

/// `(file name, contents)` of every shipped problem under `problems/`.
pub const BUILTIN_FILES: &[(&str, &str)] = &[
    ("rhino_xr3_positioner.toml", include_str!("../../problems/rhino_xr3_positioner.toml")),
    ("rhino_xr3_positioner_tight.toml", include_str!("../../problems/rhino_xr3_positioner_tight.toml")),
    ("paper_example1.toml", include_str!("../../problems/paper_example1.toml")),
    ("paper_example2.toml", include_str!("../../problems/paper_example2.toml")),
    ("tight_example1.toml", include_str!("../../problems/tight_example1.toml")),
];

/// The built-in default problem's file name.
pub const DEFAULT_PROBLEM: &str = "rhino_xr3_positioner.toml";

/// The built-in problem `rp-planner run` follows when no file is given: the paper's example 1.
pub const DEFAULT_RUN_PROBLEM: &str = "paper_example1.toml";

/// The contents of a built-in file by name.
pub fn builtin_file(name: &str) -> Option<&'static str> {
    BUILTIN_FILES.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}
