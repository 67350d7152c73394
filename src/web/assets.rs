//! The page and its scripts, embedded in the binary: the view loads nothing from elsewhere.
//!
//! The files live in `web/`: the page, its ES modules (`app.js` wires the others) and the
//! vendored libraries in `web/vendor/`, each with its licence and version in
//! `web/vendor/README.md`. Depends on nothing.

/// (path, content type, bytes) of every file served.
const FILES: &[(&str, &str, &[u8])] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_bytes!("../../web/index.html"),
    ),
    (
        "/app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/app.js"),
    ),
    (
        "/common.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/common.js"),
    ),
    (
        "/feed.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/feed.js"),
    ),
    (
        "/hud.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/hud.js"),
    ),
    (
        "/charts.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/charts.js"),
    ),
    (
        "/controls.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/controls.js"),
    ),
    (
        "/replay.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/replay.js"),
    ),
    (
        "/scene.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/scene.js"),
    ),
    (
        "/style.css",
        "text/css; charset=utf-8",
        include_bytes!("../../web/style.css"),
    ),
    (
        "/vendor/three/three.module.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/three/three.module.js"),
    ),
    (
        "/vendor/three/three.core.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/three/three.core.js"),
    ),
    (
        "/vendor/three/OrbitControls.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/three/OrbitControls.js"),
    ),
    (
        "/vendor/uplot/uPlot.iife.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/uplot/uPlot.iife.min.js"),
    ),
    (
        "/vendor/uplot/uPlot.min.css",
        "text/css; charset=utf-8",
        include_bytes!("../../web/vendor/uplot/uPlot.min.css"),
    ),
    (
        "/favicon.ico",
        "image/svg+xml",
        include_bytes!("../../web/favicon.svg"),
    ),
];

/// The content type and bytes served at `path` (`/index.html` is `/`).
pub fn find(path: &str) -> Option<(&'static str, &'static [u8])> {
    let path = if path == "/index.html" { "/" } else { path };
    FILES
        .iter()
        .find(|(p, _, _)| *p == path)
        .map(|&(_, mime, body)| (mime, body))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paths a script imports, as its `import … from '…'` lines name them.
    fn imports(script: &str) -> Vec<String> {
        script
            .lines()
            .filter(|l| l.starts_with("import "))
            .filter_map(|l| l.split(" from ").nth(1))
            .map(|from| {
                from.trim_end_matches(';')
                    .trim_matches(['\'', '"'])
                    .to_owned()
            })
            .collect()
    }

    #[test]
    fn every_module_a_served_script_imports_is_served() {
        let mut checked = 0;
        for &(path, mime, body) in FILES {
            if !mime.starts_with("text/javascript") || path.starts_with("/vendor/") {
                continue;
            }
            let script = std::str::from_utf8(body).expect("the page's scripts are UTF-8");
            for import in imports(script) {
                let served = match import.strip_prefix("./") {
                    Some(relative) => format!("/{relative}"),
                    None => import.clone(),
                };
                assert!(
                    find(&served).is_some(),
                    "{path} imports {import}, not served"
                );
                checked += 1;
            }
        }
        assert!(
            checked >= 6,
            "only {checked} imports found: the parser missed them"
        );
    }

    #[test]
    fn every_file_the_page_links_is_served_and_the_page_at_the_root_too() {
        let (mime, body) = find("/index.html").expect("served");
        assert!(mime.starts_with("text/html"));
        assert_eq!(Some((mime, body)), find("/"));
        let html = std::str::from_utf8(body).expect("the page is UTF-8");
        let links: Vec<&str> = html
            .split('"')
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|w| w[0].ends_with(" src=") || w[0].ends_with(" href="))
            .map(|w| w[1])
            .collect();
        assert!(links.contains(&"/app.js"), "{links:?}");
        for link in &links {
            assert!(find(link).is_some(), "index.html links {link}, not served");
        }
        assert!(find("/nothing.js").is_none());
    }
}
