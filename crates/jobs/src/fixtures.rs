//! What the end-to-end tests of `carve validate` and `cargo xtask validate` share: a
//! scenarios folder small enough for a test, and a `summary.json` without what differs
//! between two runs of one comparison.

use std::path::{Path, PathBuf};

/// Writes `dir/scenarios/` holding only the shipped R600 on the linear spring model, its
/// board path made absolute, and returns that folder. Validated from it, the DEM model
/// is reported as not run, so a comparison takes seconds.
pub fn spring_only_scenarios(dir: &Path) -> std::io::Result<PathBuf> {
    let sc = dir.join("scenarios");
    std::fs::create_dir_all(&sc)?;
    let board = std::fs::canonicalize(crate::paths::shipped("scenarios/boards/r600.ron"))?;
    let text = std::fs::read_to_string(crate::paths::shipped("scenarios/paper/r600-spring.ron"))?
        .replace(
            "\"../boards/r600.ron\"",
            &format!("{:?}", board.display().to_string()),
        );
    std::fs::write(sc.join("r600-spring.ron"), text)?;
    Ok(sc)
}

/// The `summary.json` at `path` without its wall times (`wall_s`, at any depth) and its
/// output folder (`options.out`): what two runs of the same comparison must share.
pub fn comparable_summary(path: &Path) -> Result<serde_json::Value, String> {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    strip(&mut v);
    v.get_mut("options")
        .and_then(|o| o.as_object_mut())
        .ok_or_else(|| format!("{}: no options object", path.display()))?
        .remove("out");
    Ok(v)
}
