//! The page's files, embedded at build time (`build.rs` reads `crates/tandem-device/web/`).

include!(concat!(env!("OUT_DIR"), "/web_assets.rs"));

/// The embedded file at URL path `path` (`/` is `index.html`) and its content type.
pub fn page_asset(path: &str) -> Option<(&'static [u8], &'static str)> {
    let rel = path.trim_start_matches('/');
    let rel = if rel.is_empty() { "index.html" } else { rel };
    let i = ASSETS.binary_search_by(|(p, _)| (*p).cmp(rel)).ok()?;
    Some((ASSETS[i].1, content_type(rel)))
}

/// The content type of a file, by its extension.
fn content_type(path: &str) -> &'static str {
    match path.rsplit('.').next().unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "png" => "image/png",
        "svg" => "image/svg+xml",
        "txt" | "md" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}
