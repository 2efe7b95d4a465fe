//! The link check of the built guide: every relative `href`/`src` of every HTML page must name a
//! file inside the output folder, and every `#anchor` an `id` of the page it points to.
//!
//! A small scanner of start tags and their attributes, written here rather than taken from an HTML
//! crate: mdBook's output is its own well-formed HTML, and the check needs only attribute values.

use crate::Result;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

/// One page's ids and its relative links (`href`/`src` values, decoded).
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Page {
    pub ids: BTreeSet<String>,
    pub links: Vec<String>,
}

/// The value of `&amp;`-style entities mdBook and pulldown-cmark write in attributes.
fn unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&#x27;", "'")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

/// `%20`-style escapes of a URL path.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) = u8::from_str_radix(&s[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The attributes of one start tag's text (between `<name` and `>`).
fn attributes(tag: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = tag;
    loop {
        rest = rest.trim_start_matches(|c: char| c.is_whitespace() || c == '/');
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '=' || c == '>' || c == '/').unwrap_or(rest.len());
        if name_end == 0 {
            return out;
        }
        let name = rest[..name_end].to_ascii_lowercase();
        rest = rest[name_end..].trim_start();
        let Some(after_eq) = rest.strip_prefix('=') else {
            out.push((name, String::new()));
            continue;
        };
        let after_eq = after_eq.trim_start();
        let (value, next) = match after_eq.chars().next() {
            Some(q @ ('"' | '\'')) => match after_eq[1..].find(q) {
                Some(end) => (&after_eq[1..1 + end], &after_eq[end + 2..]),
                None => (&after_eq[1..], ""),
            },
            _ => {
                let end = after_eq.find(char::is_whitespace).unwrap_or(after_eq.len());
                (&after_eq[..end], &after_eq[end..])
            }
        };
        out.push((name, unescape(value)));
        rest = next;
    }
}

/// Scans one page: comments and the bodies of `<script>`/`<style>` are skipped.
pub(crate) fn scan(html: &str) -> Page {
    let mut page = Page::default();
    let mut i = 0;
    while let Some(off) = html[i..].find('<') {
        let start = i + off;
        let rest = &html[start..];
        if rest.starts_with("<!--") {
            i = start + rest.find("-->").map_or(rest.len(), |e| e + 3);
            continue;
        }
        // The tag ends at the first `>` outside quotes.
        let mut quote = None;
        let mut end = rest.len();
        for (k, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => {
                    end = k;
                    break;
                }
                _ => {}
            }
        }
        let inner = &rest[1..end];
        i = start + (end + 1).min(rest.len());
        let name_end = inner.find(|c: char| c.is_whitespace() || c == '>' || c == '/').unwrap_or(inner.len());
        let name = inner[..name_end].to_ascii_lowercase();
        if name.is_empty() || name.starts_with('!') || name.starts_with('?') {
            continue;
        }
        for (attr, value) in attributes(&inner[name_end..]) {
            match attr.as_str() {
                "id" if !value.is_empty() => {
                    page.ids.insert(value);
                }
                "name" if name == "a" && !value.is_empty() => {
                    page.ids.insert(value);
                }
                "href" | "src" if is_relative(&value) => page.links.push(value),
                _ => {}
            }
        }
        if name == "script" || name == "style" {
            let close = format!("</{name}");
            i += html[i..].to_ascii_lowercase().find(&close).unwrap_or(html.len() - i);
        }
    }
    page
}

/// Not a link to check: another scheme (`https:`, `mailto:`, `javascript:`, `data:`) or another host.
fn is_relative(link: &str) -> bool {
    if link.is_empty() || link.starts_with("//") {
        return false;
    }
    let scheme_end = link.find(':');
    let path_start = link.find(['/', '#', '?']);
    !matches!((scheme_end, path_start), (Some(c), Some(p)) if c < p)
        && !matches!((scheme_end, path_start), (Some(_), None))
}

/// Every HTML file under `dir`, by its path relative to `dir`.
fn html_files(dir: &Path, rel: &Path, out: &mut Vec<PathBuf>) -> Result {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in rd.flatten() {
        let p = entry.path();
        let r = rel.join(entry.file_name());
        if p.is_dir() {
            html_files(&p, &r, out)?;
        } else if p.extension().is_some_and(|x| x == "html") {
            out.push(r);
        }
    }
    Ok(())
}

/// `base/../x` folded, refusing a path that climbs out of the output folder (`None`).
fn normalise(p: &Path) -> Option<PathBuf> {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir if !out.pop() => return None,
            Component::ParentDir => {}
            Component::Normal(n) => out.push(n),
            _ => {}
        }
    }
    Some(out)
}

/// The broken links of a set of pages (path relative to the output root → page), with `exists`
/// saying whether a non-HTML file is there. Each entry: `page: link (why)`.
pub(crate) fn broken(pages: &BTreeMap<PathBuf, Page>, exists: impl Fn(&Path) -> bool) -> Vec<String> {
    let mut bad = Vec::new();
    for (from, page) in pages {
        for link in &page.links {
            let no_query = link.split('?').next().unwrap_or("");
            let (path, anchor) = match no_query.split_once('#') {
                Some((p, a)) => (p, Some(percent_decode(a))),
                None => (no_query, None),
            };
            let path = percent_decode(path);
            let target = if path.is_empty() {
                Some(from.clone())
            } else if let Some(abs) = path.strip_prefix('/') {
                normalise(Path::new(abs))
            } else {
                normalise(&from.parent().unwrap_or(Path::new("")).join(&path))
            };
            let Some(mut target) = target else {
                bad.push(format!("{}: {link} (climbs out of the book)", from.display()));
                continue;
            };
            if path.ends_with('/') || target.as_os_str().is_empty() {
                target.push("index.html");
            }
            match (pages.get(&target), anchor) {
                (Some(p), Some(a)) if !a.is_empty() && !p.ids.contains(&a) => {
                    bad.push(format!("{}: {link} (no id `{a}` in {})", from.display(), target.display()))
                }
                (Some(_), _) => {}
                (None, _) if exists(&target) => {}
                (None, _) => bad.push(format!("{}: {link} (no file {})", from.display(), target.display())),
            }
        }
    }
    bad
}

/// Scans every page of a built book; returns (pages, links checked) or the list of broken links.
pub(crate) fn check_dir(dir: &Path) -> Result<(usize, usize)> {
    let mut files = Vec::new();
    html_files(dir, Path::new(""), &mut files)?;
    if files.is_empty() {
        return Err(format!("{}: no HTML pages (was the book built?)", dir.display()));
    }
    let mut pages = BTreeMap::new();
    for f in files {
        let path = dir.join(&f);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        pages.insert(f, scan(&text));
    }
    let links = pages.values().map(|p| p.links.len()).sum();
    let bad = broken(&pages, |p| dir.join(p).is_file());
    if bad.is_empty() {
        Ok((pages.len(), links))
    } else {
        Err(format!("{} broken links in the guide:\n  {}", bad.len(), bad.join("\n  ")))
    }
}

/// The relative link targets of a markdown text (`[text](target)` and `![alt](target)`), outside
/// code: each without its `#anchor`; web links (with a scheme) and bare anchors are left out.
pub(crate) fn markdown_links(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fence = false;
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        // Inline code spans are dropped first: `[x](y)` inside backticks is not a link.
        let text: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        let mut rest = text.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].split_whitespace().next().unwrap_or("");
            let path = target.split('#').next().unwrap_or("");
            if !path.is_empty() && is_relative(path) {
                out.push(percent_decode(path));
            }
            rest = &rest[end..];
        }
    }
    out
}

/// The links of `README.md` (at `root`) that name no file, relative to `root`.
pub(crate) fn check_readme(root: &Path) -> Result<usize> {
    let path = root.join("README.md");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let links = markdown_links(&text);
    let bad: Vec<&String> = links.iter().filter(|l| !root.join(l).exists()).collect();
    if bad.is_empty() {
        Ok(links.len())
    } else {
        let list: Vec<&str> = bad.iter().map(|s| s.as_str()).collect();
        Err(format!("README.md links to {} files that do not exist: {}", bad.len(), list.join(", ")))
    }
}

#[cfg(test)]
#[path = "links_tests.rs"]
mod tests;
