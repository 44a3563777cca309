//! Where the project's files are: the assets folder (robot, scenes, tasks).

use std::path::PathBuf;

/// The assets folder: `$EC_STUDIO_ASSETS`, else `./assets`, else the one in the source tree.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("EC_STUDIO_ASSETS") {
        return PathBuf::from(dir);
    }
    let cwd = PathBuf::from("assets");
    if cwd.join("robot").is_dir() {
        return cwd;
    }
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets"))
}

/// A scene file under `assets/scenes`.
pub fn scene(name: &str) -> PathBuf {
    assets_dir().join("scenes").join(name)
}

/// The task folder: `assets/tasks`.
pub fn tasks_dir() -> PathBuf {
    assets_dir().join("tasks")
}

/// The browser app as Vite built it: `$EC_STUDIO_WEB`, else `./web/dist`, else the one in the
/// source tree (`npm run build` in `web/`, which the set-up runs).
pub fn web_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("EC_STUDIO_WEB") {
        return PathBuf::from(dir);
    }
    let cwd = PathBuf::from("web/dist");
    if cwd.join("index.html").is_file() {
        return cwd;
    }
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../web/dist"))
}
