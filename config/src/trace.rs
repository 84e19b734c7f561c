//! `--trace FILE` of every role: a Chrome/Perfetto trace of the `tracing` spans (env step, π inference, publish, receive, each update), written when the returned guard drops.

use std::path::Path;

use tracing_subscriber::layer::SubscriberExt;

/// Keeps the trace open; dropping it flushes the file.
pub struct TraceGuard {
    _chrome: tracing_chrome::FlushGuard,
}

/// Installs the Chrome-trace subscriber writing to `path`; without a path, spans cost nothing
/// beyond a disabled-callsite check.
pub fn init(path: Option<&Path>) -> Option<TraceGuard> {
    let path = path?;
    let (layer, guard) = tracing_chrome::ChromeLayerBuilder::new().file(path).include_args(true).build();
    let subscriber = tracing_subscriber::registry().with(layer);
    tracing::subscriber::set_global_default(subscriber).ok()?;
    Some(TraceGuard { _chrome: guard })
}

/// Merges per-process traces into one file: each process gets its own pid and a name, so
/// Perfetto shows the roles as separate tracks.
pub fn merge(parts: &[(String, std::path::PathBuf)], out: &Path) -> std::io::Result<usize> {
    let mut all = Vec::new();
    for (pid, (name, path)) in parts.iter().enumerate() {
        let Ok(text) = std::fs::read_to_string(path) else { continue };
        // A process killed mid-write leaves an unterminated array: close it.
        let text = text.trim_end().trim_end_matches(',');
        let text = if text.ends_with(']') { text.to_string() } else { format!("{text}]") };
        let events: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap_or_default();
        all.push(serde_json::json!({"name": "process_name", "ph": "M", "pid": pid + 1, "args": {"name": name}}));
        for mut e in events {
            e["pid"] = serde_json::json!(pid + 1);
            all.push(e);
        }
        let _ = std::fs::remove_file(path);
    }
    std::fs::write(out, serde_json::to_vec(&all).map_err(std::io::Error::other)?)?;
    Ok(all.len())
}
