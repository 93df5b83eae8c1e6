//! The self-contained viewer: one HTML file with its style, script and the replay inlined (no
//! network, no server; it opens from disk).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::ReplayError;
use crate::format::Replay;

const TEMPLATE: &str = include_str!("viewer/viewer.html");
const STYLE: &str = include_str!("viewer/viewer.css");
const SCRIPT: &str = include_str!("viewer/viewer.js");

/// The viewer page for `replay`.
pub fn render(replay: &Replay) -> Result<String, ReplayError> {
    // Inside a <script> element only `</` can end the element early; `<\/` is the same JSON.
    let data = replay.to_json()?.replace("</", "<\\/");
    let title = html_escape(&format!(
        "weave replay: {} / {} / {:.0} % CAV / seed {}",
        replay.header.run.scenario,
        replay.header.run.controller,
        100.0 * replay.header.run.penetration,
        replay.header.run.seed
    ));
    Ok(TEMPLATE
        .replacen("{{TITLE}}", &title, 2)
        .replacen("/*{{STYLE}}*/", STYLE, 1)
        .replacen("/*{{SCRIPT}}*/", SCRIPT, 1)
        .replacen("{{DATA}}", &data, 1))
}

/// Write the viewer page for `replay` to `path` atomically.
pub fn write_html(replay: &Replay, path: &Path) -> Result<(), ReplayError> {
    write_atomic(path, render(replay)?.as_bytes())
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Write `bytes` to `path` through a temporary file in the same folder, then rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReplayError> {
    let io = |source| ReplayError::Io { path: path.to_path_buf(), source };
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    let tmp: PathBuf = path.with_file_name(name);
    {
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(bytes).map_err(io)?;
        f.sync_all().map_err(io)?;
    }
    std::fs::rename(&tmp, path).map_err(io)
}
