//! The user's cache folder, shared by the pipeline cache and the pass-1 cache: never the
//! scene's folder (it may be read-only, or under version control).

use std::path::PathBuf;

/// `$RADIORAY_CACHE_DIR`, else `$XDG_CACHE_HOME/radioray`, else `~/.cache/radioray`;
/// None when none of the variables is set. Empty values count as unset.
pub fn user_cache_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    var("RADIORAY_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("radioray")))
        .or_else(|| var("HOME").map(|h| h.join(".cache/radioray")))
}
