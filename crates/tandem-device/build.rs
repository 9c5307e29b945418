//! Embeds the operator station's page (`web/`, every file) in the crate: writes
//! `$OUT_DIR/web_assets.rs`, a sorted table of `(path, bytes)` read by `src/web/assets.rs`.

use std::path::{Path, PathBuf};

fn main() {
    // Read at run time, not compiled in (`env!`): a build-script binary is reused from the
    // cache for a checkout at another path, and would then embed the old path's files (or
    // none at all when that path is gone).
    let manifest_dir =
        std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest_dir).join("web");
    println!("cargo:rerun-if-changed={}", root.display());
    let mut files = Vec::new();
    collect(&root, &root, &mut files);
    assert!(
        files.iter().any(|(rel, _)| rel == "index.html"),
        "the operator page is missing: no index.html in {}",
        root.display()
    );
    files.sort();
    let mut out = String::from("/// The page's files, by path relative to `web/`, sorted.\n");
    out.push_str("pub static ASSETS: &[(&str, &[u8])] = &[\n");
    for (rel, abs) in &files {
        out.push_str(&format!(
            "    ({rel:?}, include_bytes!({:?})),\n",
            abs.display().to_string()
        ));
    }
    out.push_str("];\n");
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(dest.join("web_assets.rs"), out).expect("OUT_DIR is writable");
}

/// Every file below `dir` (hidden files and folders, `node_modules` left out), with its path
/// relative to `root` in `/` form.
fn collect(root: &Path, dir: &Path, files: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with('.') || name == "node_modules" {
            continue;
        }
        println!("cargo:rerun-if-changed={}", path.display());
        if path.is_dir() {
            collect(root, &path, files);
        } else if let Ok(rel) = path.strip_prefix(root) {
            let rel: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().to_string())
                .collect();
            files.push((rel.join("/"), path));
        }
    }
}
