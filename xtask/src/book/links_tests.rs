//! The checker against pages written here: it passes a book whose links resolve and names each
//! broken link (a missing page, a missing anchor, a link out of the book, a missing image).

use super::*;

fn pages(list: &[(&str, &str)]) -> BTreeMap<PathBuf, Page> {
    list.iter().map(|(p, html)| (PathBuf::from(p), scan(html))).collect()
}

#[test]
fn scan_reads_ids_and_relative_links_only() {
    let p = scan(
        r##"<!-- <a href="gone.html"> --><h2 id="a-b"><a class="header" href="#a-b">A</a></h2>
        <a href="https://example.org/x">x</a><a href='x.html?y=1&amp;z#q'>y</a><img src="img/a%20b.png">
        <script>var s = "<a href=\"nope.html\">";</script><a href=mailto:me@x>m</a><p id=plain>"##,
    );
    assert_eq!(p.ids, ["a-b", "plain"].iter().map(|s| s.to_string()).collect());
    assert_eq!(p.links, vec!["#a-b", "x.html?y=1&z#q", "img/a%20b.png"]);
}

#[test]
fn a_book_whose_links_resolve_passes() {
    let book = pages(&[
        ("index.html", r##"<a href="ch/one.html#set-up">1</a><a href="ch/">dir</a><img src="img/a%20b.png">"##),
        ("ch/one.html", r##"<h1 id="set-up">S</h1><a href="../index.html">back</a><a href="#set-up">here</a>"##),
        ("ch/index.html", r##"<a href="/index.html">root</a>"##),
    ]);
    let bad = broken(&book, |p| p == Path::new("img/a b.png"));
    assert!(bad.is_empty(), "{bad:?}");
}

#[test]
fn every_kind_of_broken_link_is_named() {
    let book = pages(&[
        ("index.html", r##"<a href="missing.html">a</a><a href="one.html#nowhere">b</a><a href="#top">c</a>"##),
        ("one.html", r##"<h1 id="there">T</h1><a href="../../README.md">d</a><img src="img/gone.png">"##),
    ]);
    let bad = broken(&book, |_| false);
    assert_eq!(
        bad,
        vec![
            "index.html: missing.html (no file missing.html)",
            "index.html: one.html#nowhere (no id `nowhere` in one.html)",
            "index.html: #top (no id `top` in index.html)",
            "one.html: ../../README.md (climbs out of the book)",
            "one.html: img/gone.png (no file img/gone.png)",
        ]
    );
}

#[test]
fn check_dir_fails_on_a_broken_link_in_a_folder() {
    let dir = std::env::temp_dir().join(format!("xtask-book-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("img")).unwrap();
    std::fs::write(dir.join("img/a.png"), b"png").unwrap();
    std::fs::write(dir.join("index.html"), r##"<h1 id="x">x</h1><a href="#x">x</a><img src="img/a.png">"##).unwrap();
    assert_eq!(check_dir(&dir), Ok((1, 2)));
    std::fs::write(dir.join("page.html"), r##"<a href="index.html#y">y</a>"##).unwrap();
    let err = check_dir(&dir).unwrap_err();
    assert!(
        err.contains("1 broken links") && err.contains("page.html: index.html#y (no id `y` in index.html)"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn markdown_links_skip_code_web_links_and_anchors() {
    let md = "See [a](book/src/a.md#x), ![p](img/a%20b.gif) and [w](https://x.org/y).\n\
              `[not](code.md)` [top](#top)\n```\n[fenced](f.md)\n```\n[b](LICENSE-MIT)";
    assert_eq!(markdown_links(md), vec!["book/src/a.md", "img/a b.gif", "LICENSE-MIT"]);
}

#[test]
fn check_readme_names_a_missing_file() {
    let dir = std::env::temp_dir().join(format!("xtask-readme-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("LICENSE-MIT"), "MIT").unwrap();
    std::fs::write(dir.join("README.md"), "[l](LICENSE-MIT)").unwrap();
    assert_eq!(check_readme(&dir), Ok(1));
    std::fs::write(dir.join("README.md"), "[l](LICENSE-MIT) [g](book/src/gone.md#a)").unwrap();
    assert_eq!(check_readme(&dir), Err("README.md links to 1 files that do not exist: book/src/gone.md".to_string()));
    std::fs::remove_dir_all(&dir).unwrap();
}
