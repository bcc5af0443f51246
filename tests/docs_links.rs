//! The front page and the manual hold together (issue 19, item 4): every relative link and
//! image in README.md and docs/*.md names a file that exists, every `#anchor` a heading of
//! its target (GitHub's slugs), every figure in docs/figures/ is shown somewhere, every
//! chapter is in the index and in the doctest; README.md stays a front page (at most 350
//! lines) with its two set-up commands unchanged.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const README_MAX_LINES: usize = 350;
/// The README's set-up commands ("On a fresh machine"), as they were when the README
/// became the front page: the paper flight (figures and summary) and every test.
const SETUP_COMMANDS: [&str; 2] = [
    "cargo run --release --bin uav-erg -- fly scenarios/paper.toml --plant ideal --out out/paper",
    "bash scripts/test.sh",
];

/// README.md and every docs/*.md, sorted.
fn markdown_files() -> Vec<PathBuf> {
    let mut files = vec![Path::new(ROOT).join("README.md")];
    let mut docs: Vec<PathBuf> = fs::read_dir(Path::new(ROOT).join("docs"))
        .expect("docs/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    assert!(!docs.is_empty(), "no chapter in docs/");
    files.extend(docs);
    files
}

/// The lines outside fenced code blocks, with their 1-based numbers.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut fence: Option<&str> = None;
    for (k, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let marker = if t.starts_with("```") {
            Some("```")
        } else if t.starts_with("~~~") {
            Some("~~~")
        } else {
            None
        };
        match (fence, marker) {
            (None, Some(m)) => fence = Some(m),
            (Some(f), Some(m)) if f == m => fence = None,
            (None, None) => out.push((k + 1, line)),
            _ => {}
        }
    }
    assert!(fence.is_none(), "an unclosed code fence");
    out
}

/// `line` with its inline code spans blanked out (a run of n backticks up to the next run
/// of exactly n; an unclosed run is literal).
fn without_code_spans(line: &str) -> String {
    let b = line.as_bytes();
    let mut out = String::with_capacity(line.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'`' {
            let next = line[i..].find('`').map_or(b.len(), |k| i + k);
            out.push_str(&line[i..next]);
            i = next;
            continue;
        }
        let n = b[i..].iter().take_while(|&&c| c == b'`').count();
        let mut j = i + n;
        let mut close = None;
        while j < b.len() {
            if b[j] == b'`' {
                let m = b[j..].iter().take_while(|&&c| c == b'`').count();
                if m == n {
                    close = Some(j + m);
                    break;
                }
                j += m;
            } else {
                j += 1;
            }
        }
        match close {
            Some(end) => {
                out.push_str(&" ".repeat(end - i));
                i = end;
            }
            None => {
                out.push_str(&line[i..i + n]);
                i += n;
            }
        }
    }
    out
}

/// The targets of the inline links and images `[..](target)`, `![..](target)` of a line.
fn link_targets(line: &str) -> Vec<String> {
    let line = without_code_spans(line);
    let mut out = Vec::new();
    let mut rest = line.as_str();
    while let Some(k) = rest.find("](") {
        let after = &rest[k + 2..];
        let Some(end) = after.find(')') else { break };
        let raw = after[..end].trim();
        // `<target>` or `target "title"`
        let target = if let Some(s) = raw.strip_prefix('<') {
            s.split('>').next().unwrap_or("")
        } else {
            raw.split_whitespace().next().unwrap_or("")
        };
        out.push(target.to_string());
        rest = &after[end..];
    }
    out
}

/// GitHub's anchor for a heading: lowercase, punctuation but '-' and '_' removed, each
/// space a '-'.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The ATX headings (outside code) of a Markdown text.
fn headings(text: &str) -> Vec<String> {
    prose_lines(text)
        .into_iter()
        .filter_map(|(_, line)| {
            let hashes = line.bytes().take_while(|&c| c == b'#').count();
            if !(1..=6).contains(&hashes) || !line[hashes..].starts_with(' ') {
                return None;
            }
            Some(
                line[hashes..]
                    .trim()
                    .trim_end_matches('#')
                    .trim()
                    .to_string(),
            )
        })
        .collect()
}

/// The anchors GitHub gives a file's headings (a repeated slug gets -1, -2, ...).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    for h in headings(text) {
        let base = slug(&h);
        let mut a = base.clone();
        let mut n = 0;
        while seen.contains(&a) {
            n += 1;
            a = format!("{base}-{n}");
        }
        seen.insert(a);
    }
    seen
}

fn rel(p: &Path) -> String {
    p.strip_prefix(ROOT).unwrap_or(p).display().to_string()
}

/// Every broken relative link or anchor of these Markdown files, one line each.
fn broken_links(files: &[PathBuf]) -> Vec<String> {
    let mut broken = Vec::new();
    for file in files {
        let text = fs::read_to_string(file).unwrap();
        let dir = file.parent().unwrap();
        for (n, line) in prose_lines(&text) {
            for target in link_targets(line) {
                let lower = target.to_lowercase();
                if target.is_empty()
                    || lower.starts_with("http://")
                    || lower.starts_with("https://")
                    || lower.starts_with("mailto:")
                {
                    continue;
                }
                let at = format!("{}:{n}: ({target})", rel(file));
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let dest = if path.is_empty() {
                    file.clone()
                } else {
                    dir.join(path)
                };
                if !dest.exists() {
                    broken.push(format!("{at}: no file {}", rel(&dest)));
                    continue;
                }
                let Some(anchor) = anchor else { continue };
                if dest.extension().is_none_or(|x| x != "md") {
                    broken.push(format!("{at}: an anchor into a file that is not Markdown"));
                    continue;
                }
                let known = anchors(&fs::read_to_string(&dest).unwrap());
                if !known.contains(anchor) {
                    broken.push(format!(
                        "{at}: no heading with anchor #{anchor} in {}",
                        rel(&dest)
                    ));
                }
            }
        }
    }
    broken
}

#[test]
fn every_relative_link_and_image_resolves() {
    let files = markdown_files();
    let broken = broken_links(&files);
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_checker_sees_a_broken_file_a_broken_anchor_and_skips_code() {
    let dir = std::env::temp_dir().join(format!("uav-erg-docs-links-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let md = dir.join("a.md");
    fs::write(
        &md,
        "# A title (`with code`)\n\n## A title (with code)\n\n\
         [ok](#a-title-with-code) [ok](#a-title-with-code-1) [ok](a.md#a-title-with-code)\n\
         [web](https://example.com/x.md) ![img](missing.png) [bad](#no-such-heading)\n\
         `[in code](nowhere.md)`\n```sh\n# not a heading\n[in a fence](nowhere.md)\n```\n",
    )
    .unwrap();
    let broken = broken_links(std::slice::from_ref(&md));
    fs::remove_dir_all(&dir).unwrap();
    assert_eq!(broken.len(), 2, "{broken:#?}");
    assert!(broken[0].contains("(missing.png): no file"), "{broken:#?}");
    assert!(
        broken[1].contains("no heading with anchor #no-such-heading"),
        "{broken:#?}"
    );
}

#[test]
fn github_slugs() {
    assert_eq!(
        slug("Results: the paper's flight (section 6)"),
        "results-the-papers-flight-section-6"
    );
    assert_eq!(
        slug("Robust margin (`erg.disturbance_accel_max = d_max` [m/s^2], 0 = off)"),
        "robust-margin-ergdisturbance_accel_max--d_max-ms2-0--off"
    );
    assert_eq!(
        slug("FMU: FMI 3.0 builds, and the importers"),
        "fmu-fmi-30-builds-and-the-importers"
    );
}

#[test]
fn the_readme_is_a_front_page_with_its_two_setup_commands() {
    let readme = fs::read_to_string(Path::new(ROOT).join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines (at most {README_MAX_LINES})"
    );
    // the set-up section's code block holds exactly the two commands (and their comments)
    let section = readme
        .split("\n## On a fresh machine\n")
        .nth(1)
        .expect("README.md has a section \"On a fresh machine\"");
    let block = section
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("\n```").next())
        .expect("\"On a fresh machine\" starts with a ```sh block");
    let commands: Vec<&str> = block
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(
        commands, SETUP_COMMANDS,
        "the README's set-up commands changed"
    );
}

#[test]
fn every_figure_is_shown_and_every_chapter_is_indexed_and_doctested() {
    let files = markdown_files();
    let mut shown = BTreeSet::new();
    for file in &files {
        let text = fs::read_to_string(file).unwrap();
        for (_, line) in prose_lines(&text) {
            for t in link_targets(line) {
                if let Ok(p) = file.parent().unwrap().join(&t).canonicalize() {
                    shown.insert(p);
                }
            }
        }
    }
    let figures = Path::new(ROOT).join("docs/figures");
    for e in fs::read_dir(&figures).unwrap() {
        let p = e.unwrap().path().canonicalize().unwrap();
        assert!(shown.contains(&p), "{} is shown nowhere", rel(&p));
    }
    let index = fs::read_to_string(Path::new(ROOT).join("docs/README.md")).unwrap();
    let lib = fs::read_to_string(Path::new(ROOT).join("src/lib.rs")).unwrap();
    for file in &files[1..] {
        let name = file.file_name().unwrap().to_str().unwrap();
        if name != "README.md" {
            assert!(
                index.contains(&format!("]({name})")),
                "docs/README.md does not list {name}"
            );
        }
        assert!(
            lib.contains(&format!("include_str!(\"../docs/{name}\")")),
            "src/lib.rs does not doctest docs/{name}"
        );
    }
}
