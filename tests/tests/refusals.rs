//! `docs/protocol.md` §3's table of refusal rules against the code, both ways (issue 30).
//!
//! Every image is configured, through its `Endpoint`, from every shipped configuration with one
//! key changed at a time (every numeric key at 0, −1, ±10⁻³⁰, ±10³⁰, ±∞, 3·10³⁸, every integer at
//! 0, 1, 17, 65, 255, every array cut), and the `Refused` replies are collected as (image, key,
//! rule, other key). Each one must be a row of the table, and each row must be seen.

mod common;

use std::collections::BTreeSet;
use tacit_controllers::protocol::refusal::rule;

/// The rule codes by the names the table uses.
const RULES: [(&str, u8); 8] = [
    ("NOT_FINITE", rule::NOT_FINITE),
    ("NOT_POSITIVE", rule::NOT_POSITIVE),
    ("NOT_NEGATIVE", rule::NOT_NEGATIVE),
    ("AT_LEAST", rule::AT_LEAST),
    ("AT_MOST", rule::AT_MOST),
    ("ABOVE", rule::ABOVE),
    ("OUT_OF_RANGE", rule::OUT_OF_RANGE),
    ("ABOVE_IMAGE_RATE", rule::ABOVE_IMAGE_RATE),
];

fn rule_name(code: u8) -> &'static str {
    RULES.iter().find(|r| r.1 == code).map(|r| r.0).unwrap_or("?")
}

/// One row of the table: the images it covers, the key, the rules and the bound's text.
#[derive(Debug)]
struct Row {
    images: Vec<String>,
    key: String,
    rules: Vec<String>,
    bound: String,
}

fn ticked(s: &str) -> Vec<String> {
    s.split('`').skip(1).step_by(2).map(str::to_string).collect()
}

/// The rows of the table that follows the line "| image | key | rule | bound |" in §3.
fn table() -> Vec<Row> {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md")).unwrap();
    let mut lines = doc.lines().skip_while(|l| !l.starts_with("| image | key | rule | bound |")).skip(2);
    let mut rows = Vec::new();
    for l in lines.by_ref().take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(str::trim).collect();
        assert_eq!(cells.len(), 4, "a row of four cells: {l}");
        let images: Vec<String> = if cells[0] == "every image" {
            common::images::IMAGES.iter().map(|s| s.to_string()).collect()
        } else {
            // "coordinate leader, coordinate follower (note)": a parenthesised note is not an image.
            let names = cells[0].split(" (").next().unwrap();
            names.split(", ").map(str::to_string).collect()
        };
        for i in &images {
            assert!(common::images::IMAGES.contains(&i.as_str()) || i == "timer images", "unknown image `{i}` in: {l}");
        }
        let key = ticked(cells[1]);
        assert_eq!(key.len(), 1, "one key per row: {l}");
        let rules = ticked(cells[2]);
        for r in &rules {
            assert!(RULES.iter().any(|x| x.0 == r), "unknown rule `{r}` in: {l}");
        }
        rows.push(Row { images, key: key[0].clone(), rules, bound: cells[3].to_string() });
    }
    assert!(rows.len() > 20, "the table of refusal rules was not found in docs/protocol.md");
    rows
}

/// (image, key, rule, other key) of every refusal the sweep produced, with one example each.
fn seen() -> Vec<((String, String, String, String), String)> {
    let mut out: Vec<((String, String, String, String), String)> = Vec::new();
    for im in common::images::images() {
        for (file, base) in &im.configs {
            assert_eq!(common::images::configure(im.name, base), Some(None), "{} refuses {file} as shipped", im.name);
            for (what, v) in common::images::mutations(base) {
                let Some(Some(r)) = common::images::configure(im.name, &v) else { continue };
                let k = (
                    im.name.to_string(),
                    r.param().to_string(),
                    rule_name(r.rule).to_string(),
                    r.other.as_str().to_string(),
                );
                if !out.iter().any(|(x, _)| *x == k) {
                    out.push((k, format!("{file}: {what} ({r})")));
                }
            }
        }
    }
    // Rules no one-key change reaches: the adaptive leader's initial mass inside its interval.
    for (image, file, pointer, value) in EXTRA {
        let base = &common::images::images().into_iter().find(|i| i.name == image).unwrap().configs;
        let mut v = base.iter().find(|(f, _)| f == file).unwrap().1.clone();
        *v.pointer_mut(pointer).unwrap() = value.into();
        let r = common::images::configure(image, &v).flatten().unwrap_or_else(|| panic!("{file}: {pointer} accepted"));
        let k = (image.to_string(), r.param().to_string(), rule_name(r.rule).to_string(), r.other.as_str().to_string());
        out.push((k, format!("{file}: {pointer} = {value} ({r})")));
    }
    out.sort();
    out.dedup_by(|a, b| a.0 == b.0);
    out
}

/// (image, file, JSON pointer, value) of the refusals the one-key sweep cannot reach.
const EXTRA: [(&str, &str, &str, f64); 2] = [
    ("coordinate leader", "b5-unknown-mass-1d", "/params/mass_adaptation/min_kg", 3.0),
    ("planar leader", "b2-unknown-mass-vertical", "/params/mass_adaptation/min_kg", 10.0),
];

#[test]
fn every_refusal_is_in_the_table_and_every_row_is_produced() {
    let rows = table();
    let seen = seen();
    let mut missing = Vec::new();
    for ((image, key, rule, other), example) in &seen {
        let row = rows.iter().find(|r| r.images.contains(image) && &r.key == key && r.rules.contains(rule));
        match row {
            None => missing.push(format!("| {image} | `{key}` | `{rule}` | {other} | e.g. {example}")),
            Some(r) if !other.is_empty() && !ticked(&r.bound).contains(other) => {
                missing.push(format!("{image} `{key}` `{rule}`: the bound should name `{other}` ({example})"))
            }
            Some(_) => {}
        }
    }
    assert!(missing.is_empty(), "refusals the table lacks:\n{}", missing.join("\n"));
    let produced: BTreeSet<(&str, &str, &str)> =
        seen.iter().map(|((i, k, r, _), _)| (i.as_str(), k.as_str(), r.as_str())).collect();
    let mut unseen = Vec::new();
    for row in &rows {
        for image in row.images.iter().filter(|i| *i != "timer images") {
            for rule in &row.rules {
                if !produced.contains(&(image.as_str(), row.key.as_str(), rule.as_str())) {
                    unseen.push(format!("{image} `{}` `{rule}`", row.key));
                }
            }
        }
    }
    assert!(unseen.is_empty(), "rows no configuration produced (a rule the code lacks?):\n{}", unseen.join("\n"));
}
