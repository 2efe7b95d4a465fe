//! Parameters as data: `KEY=VALUE` overrides of a scenario's TOML, applied to the document before
//! its family's loader parses it, so that an override is validated exactly as the file would be.
//! `tacit … --set KEY=VALUE` and the Python package's `load(..., overrides=…)` / `sc[key] = value`
//! both go through [`apply`].
//!
//! A key is a dotted path of the TOML document (`follower.k_f_mps`, `leader.eigenvalues_per_s.0`,
//! `leader.turns.1.at_s`: array elements by index); a value is a TOML value (`0.3`, `[-10, 0, 0]`,
//! `"closed-loop"`, `{ a = 1 }`). The document is edited with `toml_edit`, so the effective
//! scenario keeps the file's comments and layout. A key the file does not have is added (the loader
//! refuses it if its table takes no such key, and [`with_nearest`] then names the nearest keys).

use crate::input::{invalid, ScenarioError};
use serde::Serialize;
use std::fmt;
use std::str::FromStr;
use toml_edit::{DocumentMut, Item, Table, Value};

/// One override: a dotted key of the scenario's TOML and the value it takes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Override {
    pub key: String,
    pub value: toml::Value,
}

impl Override {
    /// `key` set to `value`, refusing a key with an empty part (`follower..k`).
    pub fn new(key: &str, value: toml::Value) -> Result<Override, String> {
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("`{key}`: the key must be a dotted TOML path such as follower.k_f_mps"));
        }
        Ok(Override { key: key.to_string(), value })
    }
}

/// `KEY=VALUE`, the value parsed as TOML.
impl FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let Some((key, value)) = s.split_once('=') else {
            return Err(format!("`{s}`: expected KEY=VALUE, e.g. follower.k_f_mps=0.3"));
        };
        let key = key.trim();
        let value: toml::Value = value.trim().parse().map_err(|e: toml::de::Error| {
            format!(
                "`{key}`: the value `{}` is not a TOML value ({}); a string is quoted: {key}='\"text\"'",
                value.trim(),
                e.message().trim_end()
            )
        })?;
        Override::new(key, value)
    }
}

/// `key=value` with the value as TOML writes it (what `--set` takes back).
impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// `text` (from `origin`) with every override applied in order, as TOML text. A key that leads
/// through a value, an array index that is not a number or past the end, is refused naming the
/// key; anything else is for the loader to judge.
pub fn apply(text: &str, origin: &str, overrides: &[Override]) -> Result<String, ScenarioError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| ScenarioError::Parse {
        path: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    })?;
    for o in overrides {
        let value: Value = o.value.to_string().parse().map_err(|e: toml_edit::TomlError| {
            invalid(origin, &o.key, format!("cannot take {}: {}", o.value, e.message()))
        })?;
        let parts: Vec<&str> = o.key.split('.').collect();
        set_in_table(doc.as_table_mut(), "", &parts, value).map_err(|reason| invalid(origin, &o.key, reason))?;
    }
    Ok(doc.to_string())
}

/// Sets `parts` under table `t` (at dotted `path`) to `v`, adding a missing key (and tables).
fn set_in_table(t: &mut dyn toml_edit::TableLike, path: &str, parts: &[&str], v: Value) -> Result<(), String> {
    let (head, rest) = parts.split_first().ok_or("is empty")?;
    let here = if path.is_empty() { head.to_string() } else { format!("{path}.{head}") };
    match t.get_mut(head) {
        Some(item) => set_in_item(item, &here, rest, v),
        None if rest.is_empty() => {
            t.insert(head, Item::Value(v));
            Ok(())
        }
        None => {
            let mut new = Table::new();
            new.set_implicit(true);
            t.insert(head, Item::Table(new));
            let item = t.get_mut(head).ok_or("could not be added")?;
            set_in_item(item, &here, rest, v)
        }
    }
}

/// Sets `parts` under `item` (at dotted `path`) to `v`; no parts: `item` itself, keeping its comments.
fn set_in_item(item: &mut Item, path: &str, parts: &[&str], v: Value) -> Result<(), String> {
    let Some((head, rest)) = parts.split_first() else {
        return match item {
            Item::Value(old) => {
                *old = keep_decor(old, v);
                Ok(())
            }
            other => {
                *other = Item::Value(v);
                Ok(())
            }
        };
    };
    match item {
        Item::ArrayOfTables(a) => {
            let len = a.len();
            let i = index(path, head, len)?;
            let t = a.get_mut(i).ok_or_else(|| past_end(path, len, i))?;
            set_in_table(t, &format!("{path}.{head}"), rest, v)
        }
        Item::Value(val) => set_in_value(val, path, parts, v),
        Item::Table(t) => set_in_table(t, path, parts, v),
        Item::None => Err(format!("`{path}` has no value")),
    }
}

/// Sets `parts` under value `val` (at dotted `path`) to `v`.
fn set_in_value(val: &mut Value, path: &str, parts: &[&str], v: Value) -> Result<(), String> {
    let Some((head, rest)) = parts.split_first() else {
        *val = keep_decor(val, v);
        return Ok(());
    };
    let here = format!("{path}.{head}");
    match val {
        Value::Array(a) => {
            let len = a.len();
            let i = index(path, head, len)?;
            let el = a.get_mut(i).ok_or_else(|| past_end(path, len, i))?;
            set_in_value(el, &here, rest, v)
        }
        Value::InlineTable(t) => match t.get_mut(head) {
            Some(el) => set_in_value(el, &here, rest, v),
            None if rest.is_empty() => {
                t.insert(*head, v);
                Ok(())
            }
            None => Err(format!("`{here}` is not in the inline table `{path}`")),
        },
        other => Err(format!("`{path}` is a {}, not a table or an array", other.type_name())),
    }
}

/// `v` with the comments and spacing around `old`.
fn keep_decor(old: &Value, mut v: Value) -> Value {
    *v.decor_mut() = old.decor().clone();
    v
}

/// Array element `part` of the array at `path` (of `len` elements).
fn index(path: &str, part: &str, len: usize) -> Result<usize, String> {
    part.parse().map_err(|_| format!("`{path}` is an array of {len} elements: index it by number ({path}.0)"))
}

fn past_end(path: &str, len: usize, i: usize) -> String {
    format!("`{path}` has {len} elements; there is no element {i}")
}

/// Every leaf key of a TOML document, dotted (a value that is not a table is a leaf, except that an
/// array of tables is indexed): what `Scenario.keys()` lists and the nearest names come from.
pub fn keys(table: &toml::Table) -> Vec<String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => t.iter().for_each(|(k, v)| walk(&format!("{prefix}.{k}"), v, out)),
            toml::Value::Array(a) if !a.is_empty() && a.iter().all(toml::Value::is_table) => {
                a.iter().enumerate().for_each(|(i, v)| walk(&format!("{prefix}.{i}"), v, out))
            }
            _ => out.push(prefix.to_string()),
        }
    }
    let mut out = Vec::new();
    for (k, v) in table {
        walk(k, v, &mut out);
    }
    out
}

/// The value at dotted `key` of `table` (a table, an array, an element or a leaf).
pub fn get<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut cur = table.get(parts.next()?)?;
    for p in parts {
        cur = match cur {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// The keys of `table` nearest `key` (by edit distance), best first, at most three.
pub fn nearest(table: &toml::Table, key: &str) -> Vec<String> {
    let mut scored: Vec<(usize, String)> = keys(table)
        .into_iter()
        .map(|k| (strsim::levenshtein(&k, key), k))
        .filter(|(d, _)| *d <= (key.len() / 3).max(3))
        .collect();
    scored.sort();
    scored.into_iter().take(3).map(|(_, k)| k).collect()
}

/// A loader's refusal of the overridden text `text`, with the nearest keys of the document added
/// when it refused a key an override added (one the file did not have: a misspelling, most often).
pub fn with_nearest(e: ScenarioError, text: &str, overrides: &[Override]) -> ScenarioError {
    let ScenarioError::Key { path, key, message } = e else { return e };
    let added = overrides.iter().any(|o| o.key == key);
    let Ok(table) = text.parse::<toml::Table>() else { return ScenarioError::Key { path, key, message } };
    if !added || !message.contains("unknown field") {
        return ScenarioError::Key { path, key, message };
    }
    let mut without = table.clone();
    remove(&mut without, &key);
    let near = nearest(&without, &key);
    let hint = if near.is_empty() {
        format!("`{key}` is not a key this scenario takes")
    } else {
        let quoted: Vec<String> = near.iter().map(|n| format!("`{n}`")).collect();
        format!("`{key}` is not a key this scenario takes; did you mean {}?", quoted.join(" or "))
    };
    ScenarioError::Key { path, key, message: format!("{hint}\n{message}") }
}

/// Removes dotted `key` from `table`, if it is there.
fn remove(table: &mut toml::Table, key: &str) {
    let Some((parent, leaf)) = key.rsplit_once('.') else {
        table.remove(key);
        return;
    };
    let mut cur = table;
    for p in parent.split('.') {
        match cur.get_mut(p) {
            Some(toml::Value::Table(t)) => cur = t,
            _ => return,
        }
    }
    cur.remove(leaf);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(text: &str, sets: &[&str]) -> Result<String, ScenarioError> {
        let o: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
        apply(text, "t.toml", &o)
    }

    #[test]
    fn parses_key_equals_toml_value() {
        let o: Override = "follower.k_f_mps=0.3".parse().unwrap();
        assert_eq!((o.key.as_str(), o.value.clone()), ("follower.k_f_mps", toml::Value::Float(0.3)));
        let o: Override = "leader.internal_wrench=[-10,0,0]".parse().unwrap();
        assert_eq!(o.to_string(), "leader.internal_wrench=[-10, 0, 0]");
        let o: Override = "leader.law=\"tracking\"".parse().unwrap();
        assert_eq!(o.value, toml::Value::String("tracking".into()));
        assert!("k".parse::<Override>().unwrap_err().contains("expected KEY=VALUE"));
        assert!("k=fast".parse::<Override>().unwrap_err().contains("a string is quoted"));
        assert!("a..b=1".parse::<Override>().unwrap_err().contains("dotted TOML path"));
        assert!("=1".parse::<Override>().is_err());
    }

    #[test]
    fn sets_values_keeping_comments_and_adds_missing_keys() {
        let text = "# top\n[a]\nx = 1.0 # the x\nv = [1.0, 2.0]\n\n[[t]]\ny = 1\n[[t]]\ny = 2\n";
        let out = set(text, &["a.x=2.5", "a.v.1=3.0", "t.1.y=5", "a.new=true", "b.c=1"]).unwrap();
        assert!(out.starts_with("# top\n[a]\nx = 2.5 # the x\nv = [1.0, 3.0]\n"), "{out}");
        let t: toml::Table = out.parse().unwrap();
        assert_eq!(get(&t, "t.1.y"), Some(&toml::Value::Integer(5)));
        assert_eq!(get(&t, "t.0.y"), Some(&toml::Value::Integer(1)));
        assert_eq!(get(&t, "a.new"), Some(&toml::Value::Boolean(true)));
        assert_eq!(get(&t, "b.c"), Some(&toml::Value::Integer(1)));
        assert_eq!(keys(&t), ["a.new", "a.v", "a.x", "b.c", "t.0.y", "t.1.y"]); // sorted, as toml::Table is
        assert_eq!(set(text, &[]).unwrap(), text);
    }

    #[test]
    fn refuses_a_path_through_a_value_or_past_an_array() {
        let text = "[a]\nx = 1.0\nv = [1.0, 2.0]\n";
        let e = set(text, &["a.v.2=1"]).unwrap_err();
        assert_eq!(e.key(), Some("a.v.2"));
        assert!(e.to_string().contains("`a.v` has 2 elements; there is no element 2"), "{e}");
        let e = set(text, &["a.v.x=1"]).unwrap_err();
        assert!(e.to_string().contains("index it by number"), "{e}");
        let e = set(text, &["a.x.y=1"]).unwrap_err();
        assert!(e.to_string().contains("`a.x` is a float, not a table or an array"), "{e}");
    }

    #[test]
    fn names_the_nearest_keys_of_an_unknown_one() {
        let t: toml::Table = "[follower]\nk_f_mps = 0.5\nk_tau_radps = 0.2\n".parse().unwrap();
        assert_eq!(nearest(&t, "follower.k_f_mp"), ["follower.k_f_mps"]);
        assert!(nearest(&t, "plant.mass_kg").is_empty());
    }
}
