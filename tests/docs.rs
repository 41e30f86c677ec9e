//! The documentation's images and relative links point at files that exist: README.md and every
//! page in docs/. Links to a heading (`page.md#anchor`) are checked for the page and, where the
//! page is Markdown, for a heading that GitHub would give that anchor.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and docs/*.md.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    assert!(!docs.is_empty(), "docs/ holds no pages");
    pages.extend(docs);
    pages
}

/// The targets of Markdown links and images, `[text](target)` and `![alt](target)`, outside
/// code blocks and code spans.
fn targets(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut in_block = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if in_block {
            continue;
        }
        // Code spans are not links.
        let mut plain = String::new();
        for (k, part) in line.split('`').enumerate() {
            if k % 2 == 0 {
                plain.push_str(part);
            }
        }
        let mut rest = plain.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            found.push(after[..end].trim().to_string());
            rest = &after[end..];
        }
    }
    found
}

/// The anchors GitHub gives the headings of a Markdown page: lower case, spaces to hyphens,
/// punctuation other than hyphens and underscores dropped.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut in_block = false;
    let mut set = BTreeSet::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
        }
        if in_block || !line.starts_with('#') {
            continue;
        }
        let heading = line.trim_start_matches('#').trim();
        let anchor: String = heading
            .to_lowercase()
            .chars()
            .filter_map(|c| match c {
                ' ' => Some('-'),
                c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                _ => None,
            })
            .collect();
        set.insert(anchor);
    }
    set
}

#[test]
fn every_image_and_relative_link_in_the_docs_exists() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for target in targets(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (file, anchor) = match target.split_once('#') {
                Some((f, a)) => (f, Some(a)),
                None => (target.as_str(), None),
            };
            let path = if file.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(file)
            };
            checked += 1;
            if !path.exists() {
                broken.push(format!("{}: {target} (no such file)", page.display()));
                continue;
            }
            if let Some(anchor) = anchor
                && path.extension().is_some_and(|e| e == "md")
                && !anchors(&std::fs::read_to_string(&path).unwrap()).contains(anchor)
            {
                broken.push(format!("{}: {target} (no such heading)", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(
        checked > 20,
        "only {checked} links found: is the parser right?"
    );
}

#[test]
fn the_readme_shows_pictures_and_stays_short() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let images = targets(&readme)
        .into_iter()
        .filter(|t| t.ends_with(".png"))
        .count();
    assert!(images >= 8, "README.md shows {images} pictures");
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines");
}

#[test]
fn the_pictures_stay_small() {
    let mut total = 0;
    for entry in std::fs::read_dir(root().join("docs/images")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "png") {
            let size = std::fs::metadata(&path).unwrap().len();
            // The explorer's screenshot is a whole 1280 × 800 window; every other picture is
            // drawn small enough to stay near 300 kB.
            assert!(size < 700_000, "{}: {size} bytes", path.display());
            total += size;
        }
    }
    assert!(
        total < 4_000_000,
        "docs/images holds {total} bytes of pictures"
    );
}
