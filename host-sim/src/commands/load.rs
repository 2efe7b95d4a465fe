//! One scenario file of any kind, read once: its text is read (within the size cap), its `kind`
//! checked first against the kinds tacit knows, and the body parsed from that same text. A piped
//! file (`/dev/stdin`) is read once, and a misspelt kind is named as such, with the kinds there are.

use crate::input::{read_text, ScenarioError};
use crate::manip_1d::{pair, team};
use crate::{arms, Scenario};
use std::path::Path;

/// The kinds of scenario file, by their `kind` key (Scenario A's files have none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Scenario A, two unicycles carrying a bar: no `kind` key.
    Mobile,
    /// B1, two robots in one coordinate.
    Pair,
    /// B4/B5, N robots in one coordinate.
    Team,
    /// B2, two planar arms.
    Planar,
    /// B3, two spatial arms.
    Spatial,
    /// B6, three planar arms.
    TeamArms,
}

impl Kind {
    /// Every `kind` value a file may carry, with its kind.
    pub const NAMED: [(&'static str, Kind); 5] = [
        (pair::KIND, Kind::Pair),
        (team::KIND, Kind::Team),
        (arms::PLANAR_KIND, Kind::Planar),
        (arms::SPATIAL_KIND, Kind::Spatial),
        (arms::TEAM_KIND, Kind::TeamArms),
    ];

    /// How the kind is named to a user.
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Mobile => "Scenario A (two unicycles carrying a bar)",
            Kind::Pair => "`manipulator-1d` (B1)",
            Kind::Team => "`manipulator-1d-team` (B4/B5)",
            Kind::Planar => "`manipulator-planar` (B2)",
            Kind::Spatial => "`manipulator-spatial` (B3)",
            Kind::TeamArms => "`manipulator-planar-team` (B6)",
        }
    }

    /// The kind of scenario `text` (from `origin`), from its `kind` key: a value that is not a
    /// known kind is refused, naming the kinds there are (and the nearest one).
    pub fn of(text: &str, origin: &str) -> Result<Kind, ScenarioError> {
        let table: toml::Table = crate::input::parse_toml(text, origin)?;
        let Some(value) = table.get("kind") else { return Ok(Kind::Mobile) };
        let Some(name) = value.as_str() else {
            return Err(crate::input::invalid(origin, "kind", format!("is {value}; it must be a string")));
        };
        if let Some((_, k)) = Kind::NAMED.iter().find(|(n, _)| *n == name) {
            return Ok(*k);
        }
        let names: Vec<String> = Kind::NAMED.iter().map(|(n, _)| format!("`{n}`")).collect();
        let nearest = Kind::NAMED
            .iter()
            .map(|(n, _)| (strsim::levenshtein(n, name), *n))
            .min()
            .filter(|(d, _)| *d <= 3)
            .map_or(String::new(), |(_, n)| format!(" (did you mean `{n}`?)"));
        Err(ScenarioError::Parse {
            path: origin.to_string(),
            message: format!(
                "unknown kind `{name}`{nearest}, expected one of {} (a Scenario A file has no `kind`)",
                names.join(", ")
            ),
        })
    }
}

/// A loaded scenario file of any kind.
#[derive(Debug)]
pub enum AnyScenario {
    Mobile(Box<Scenario>),
    Pair(Box<pair::ManipScenario>),
    Team(Box<team::TeamScenario>),
    Planar(Box<arms::PlanarScenario>),
    Spatial(Box<arms::SpatialScenario>),
    TeamArms(Box<arms::TeamArmScenario>),
}

/// A scenario file read once: its text, where it came from, and its kind.
#[derive(Clone, Debug)]
pub struct Source {
    pub origin: String,
    pub text: String,
    pub kind: Kind,
}

impl Source {
    /// Reads `path` once (within [`crate::input::MAX_SCENARIO_BYTES`]) and checks its kind.
    pub fn read(path: &Path) -> Result<Source, ScenarioError> {
        let origin = path.display().to_string();
        let text = read_text(path)?;
        let kind = Kind::of(&text, &origin)?;
        Ok(Source { origin, text, kind })
    }

    /// Parses and validates the body with its kind's loader.
    pub fn parse(&self) -> Result<AnyScenario, ScenarioError> {
        let (t, o) = (&self.text[..], &self.origin[..]);
        Ok(match self.kind {
            Kind::Mobile => AnyScenario::Mobile(Box::new(Scenario::parse(t, o)?)),
            Kind::Pair => AnyScenario::Pair(Box::new(pair::ManipScenario::parse(t, o)?)),
            Kind::Team => AnyScenario::Team(Box::new(team::TeamScenario::parse(t, o)?)),
            Kind::Planar => AnyScenario::Planar(Box::new(arms::PlanarScenario::parse(t, o)?)),
            Kind::Spatial => AnyScenario::Spatial(Box::new(arms::SpatialScenario::parse(t, o)?)),
            Kind::TeamArms => AnyScenario::TeamArms(Box::new(arms::TeamArmScenario::parse(t, o)?)),
        })
    }
}

/// Reads and loads `path`, whatever its kind.
pub fn load(path: &Path) -> Result<AnyScenario, ScenarioError> {
    Source::read(path)?.parse()
}

/// Loads `path` as a Scenario A file, refusing a file of another kind with a sentence saying what
/// `command` takes.
pub fn load_mobile(path: &Path, command: &str) -> Result<Scenario, ScenarioError> {
    let src = Source::read(path)?;
    if src.kind != Kind::Mobile {
        return Err(ScenarioError::Parse {
            path: src.origin,
            message: format!(
                "`tacit {command}` takes Scenario A files (two unicycles carrying a bar, e.g. \
                 scenarios/mobile/a1-follower-manoeuvres.toml); this one is a {} file",
                src.kind.describe()
            ),
        });
    }
    Scenario::parse(&src.text, &src.origin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_kind_is_named_with_the_kinds_there_are() {
        let e = Kind::of("kind = \"manipulator-planr\"\nclaims = 1\n", "b.toml").unwrap_err().to_string();
        assert!(e.starts_with("b.toml: unknown kind `manipulator-planr` (did you mean `manipulator-planar`?), expected one of `manipulator-1d`"), "{e}");
        assert!(!e.contains("claims"), "{e}");
        let e = Kind::of("kind = 3\n", "b.toml").unwrap_err().to_string();
        assert!(e.contains("`kind` is 3; it must be a string"), "{e}");
        assert_eq!(Kind::of("name = \"a\"\n", "a.toml").unwrap(), Kind::Mobile);
        assert_eq!(Kind::of("kind = \"manipulator-1d\"\n", "b.toml").unwrap(), Kind::Pair);
    }
}
