//! The one dispatcher over every scenario family: a file read once ([`Source`]), its `kind` matched
//! against the families' names ([`Kind::of`]), its body parsed by its family into an
//! [`AnyScenario`], and every command's question (its facts, a run, a sweep point, a robustness
//! point) answered by the family's [`Family`] implementation. `tacit run`, `check`, `list`, `sweep`,
//! `robustness`, the report and the Python package all load through here.
//!
//! The families are listed once, in [`families!`]'s invocation below: a new family is one line there.

use crate::family::{Facts, Family, Measured, Outcome, RobustChannels};
use crate::input::{read_text, ScenarioError};
use crate::link::faults::Faults;
use crate::link::LinkKind;
use crate::output::run::RunOptions;
use crate::overrides::Override;
use std::path::Path;

/// Builds [`AnyScenario`] and [`Kind`] from the list of families, each `Variant(Type)` with `Type`
/// implementing [`Family`].
macro_rules! families {
    ($($variant:ident($ty:ty)),+ $(,)?) => {
        /// A loaded scenario file of any family.
        #[derive(Clone, Debug)]
        pub enum AnyScenario {
            $($variant(Box<$ty>)),+
        }

        /// The scenario families, in the order `tacit` lists them.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Kind {
            $($variant),+
        }

        impl Kind {
            /// Every family.
            pub const ALL: &'static [Kind] = &[$(Kind::$variant),+];

            /// The family's one name (its files' `kind`, its trace kind, Python's `kind`).
            pub fn name(self) -> &'static str {
                match self { $(Kind::$variant => <$ty as Family>::KIND),+ }
            }

            /// Whether its files declare their `kind` (Scenario A's do not).
            pub fn declared(self) -> bool {
                match self { $(Kind::$variant => <$ty as Family>::DECLARED),+ }
            }

            /// How the family is named to a user.
            pub fn describe(self) -> &'static str {
                match self { $(Kind::$variant => <$ty as Family>::TITLE),+ }
            }

            /// Whether `tacit run --animate` draws it.
            pub fn animated(self) -> bool {
                match self { $(Kind::$variant => <$ty as Family>::ANIMATED),+ }
            }

            /// The metric columns `tacit sweep` writes for it; empty: a sweep refuses it.
            pub fn sweep_metrics(self) -> &'static [&'static str] {
                match self { $(Kind::$variant => <$ty as Family>::SWEEP_METRICS),+ }
            }

            /// Parses and validates `text` (from `origin`) as a file of this family.
            pub fn parse(self, text: &str, origin: &str) -> Result<AnyScenario, ScenarioError> {
                Ok(match self {
                    $(Kind::$variant => AnyScenario::$variant(Box::new(<$ty as Family>::parse(text, origin)?))),+
                })
            }
        }

        impl AnyScenario {
            /// Its family.
            pub fn kind(&self) -> Kind {
                match self { $(AnyScenario::$variant(_) => Kind::$variant),+ }
            }

            /// What the file says of itself.
            pub fn facts(&self) -> Facts<'_> {
                match self { $(AnyScenario::$variant(s) => s.facts()),+ }
            }

            /// Runs it to the end with `opts` (see [`Family::run`]).
            pub fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
                match self { $(AnyScenario::$variant(s) => s.run(opts)),+ }
            }

            /// One sweep point (see [`Family::measure`]).
            pub fn measure(&self) -> anyhow::Result<Measured> {
                match self { $(AnyScenario::$variant(s) => s.measure()),+ }
            }

            /// The claims `tacit robustness` follows (see [`Family::robust_claims`]).
            pub fn robust_claims(&self) -> Vec<&'static str> {
                match self { $(AnyScenario::$variant(s) => s.robust_claims()),+ }
            }

            /// The channels `tacit robustness` disturbs (see [`Family::robust_channels`]).
            pub fn robust_channels(&self) -> RobustChannels {
                match self { $(AnyScenario::$variant(s) => s.robust_channels()),+ }
            }

            /// One robustness point (see [`Family::robust_point`]).
            pub fn robust_point(&self, faults: Faults, link: LinkKind) -> anyhow::Result<Vec<bool>> {
                match self { $(AnyScenario::$variant(s) => s.robust_point(faults, link)),+ }
            }
        }

        $(impl Member for $ty {
            const FAMILY: Kind = Kind::$variant;
            fn from_any(any: AnyScenario) -> Option<Self> {
                match any {
                    AnyScenario::$variant(s) => Some(*s),
                    #[allow(unreachable_patterns)]
                    _ => None,
                }
            }
        })+
    };
}

families! {
    Mobile(crate::mobile::scenario::Scenario),
    Pair(crate::one_d::pair::ManipScenario),
    Team(crate::one_d::team::TeamScenario),
    Planar(crate::arms::PlanarScenario),
    Spatial(crate::arms::SpatialScenario),
    TeamArms(crate::arms::TeamArmScenario),
}

impl Kind {
    /// The family of scenario `text` (from `origin`), from its `kind` key: no key is the family whose
    /// files declare none; a value that is not a family's name is refused, naming the names there
    /// are (and the nearest one).
    pub fn of(text: &str, origin: &str) -> Result<Kind, ScenarioError> {
        let table: toml::Table = crate::input::parse_toml(text, origin)?;
        let declared = || Kind::ALL.iter().copied().filter(|k| k.declared());
        let Some(value) = table.get("kind") else {
            let undeclared = Kind::ALL.iter().copied().find(|k| !k.declared());
            return undeclared.ok_or_else(|| crate::input::invalid(origin, "kind", "is missing".into()));
        };
        let Some(name) = value.as_str() else {
            return Err(crate::input::invalid(origin, "kind", format!("is {value}; it must be a string")));
        };
        if let Some(k) = declared().find(|k| k.name() == name) {
            return Ok(k);
        }
        let names: Vec<String> = declared().map(|k| format!("`{}`", k.name())).collect();
        let nearest = declared()
            .map(|k| (strsim::levenshtein(k.name(), name), k.name()))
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

/// A scenario file read once: its text, where it came from, and its family.
#[derive(Clone, Debug)]
pub struct Source {
    pub origin: String,
    pub text: String,
    pub kind: Kind,
}

impl Source {
    /// Reads `path` once (within [`crate::input::MAX_SCENARIO_BYTES`]) and finds its family.
    pub fn read(path: &Path) -> Result<Source, ScenarioError> {
        let origin = path.display().to_string();
        let text = read_text(path)?;
        Source::of_text(text, origin)
    }

    /// A scenario text (from `origin`), its family found.
    pub fn of_text(text: String, origin: String) -> Result<Source, ScenarioError> {
        let kind = Kind::of(&text, &origin)?;
        Ok(Source { origin, text, kind })
    }

    /// Parses and validates the body with its family's loader.
    pub fn parse(&self) -> Result<AnyScenario, ScenarioError> {
        self.kind.parse(&self.text, &self.origin)
    }

    /// The text with `overrides` applied (see [`crate::overrides::apply`]), its family found again
    /// (an override may set `kind`).
    pub fn with(self, overrides: &[Override]) -> Result<Source, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self);
        }
        let text = crate::overrides::apply(&self.text, &self.origin, overrides)?;
        Source::of_text(text, self.origin)
    }

    /// [`Source::parse`] of a text `overrides` were applied to: a key one of them added that the
    /// family does not take is refused with the nearest keys the file has.
    pub fn parse_with(&self, overrides: &[Override]) -> Result<AnyScenario, ScenarioError> {
        self.parse().map_err(|e| crate::overrides::with_nearest(e, &self.text, overrides))
    }
}

/// Reads and loads `path`, whatever its family.
pub fn load(path: &Path) -> Result<AnyScenario, ScenarioError> {
    Source::read(path)?.parse()
}

/// Reads `path`, applies `overrides` to its TOML and loads the result: the effective source (its
/// text is what ran) and the scenario.
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<(Source, AnyScenario), ScenarioError> {
    let src = Source::read(path)?.with(overrides)?;
    let sc = src.parse_with(overrides)?;
    Ok((src, sc))
}

/// Parses a scenario text of any family (`origin` names it in errors).
pub fn parse(text: &str, origin: &str) -> Result<AnyScenario, ScenarioError> {
    Kind::of(text, origin)?.parse(text, origin)
}

/// A family's scenario type, taken out of an [`AnyScenario`] of its kind.
pub trait Member: Family {
    /// The family, as a [`Kind`].
    const FAMILY: Kind;
    /// `any` as this family's scenario, or `None` for a file of another family.
    fn from_any(any: AnyScenario) -> Option<Self>;
}

/// Loads `path` as a file of family `F`, refusing a file of another family with a sentence saying
/// what `command` takes (e.g. `tacit compare` takes B1 files).
pub fn load_as<F: Member>(path: &Path, command: &str) -> Result<F, ScenarioError> {
    load_as_with(path, command, &[])
}

/// [`load_as`] with `overrides` applied to the file's TOML first.
pub fn load_as_with<F: Member>(path: &Path, command: &str, overrides: &[Override]) -> Result<F, ScenarioError> {
    take_as(Source::read(path)?.with(overrides)?, &format!("`tacit {command}`"), overrides)
}

/// Parses `text` (from `origin`) as a file of family `F`, refusing a text of another family: what
/// the report does with the shipped files (and edited copies of them) each of its sections reads.
pub fn parse_as<F: Member>(text: &str, origin: &str) -> Result<F, ScenarioError> {
    take_as(Source::of_text(text.to_string(), origin.to_string())?, "this section", &[])
}

/// `src` (with `overrides` applied) parsed as a file of family `F` (`who` takes only those).
fn take_as<F: Member>(src: Source, who: &str, overrides: &[Override]) -> Result<F, ScenarioError> {
    if src.kind != F::FAMILY {
        return Err(ScenarioError::Parse {
            path: src.origin,
            message: format!("{who} takes {} files; this one is a {} file", F::SHORT, src.kind.describe()),
        });
    }
    let origin = src.origin.clone();
    F::from_any(src.parse_with(overrides)?)
        .ok_or_else(|| ScenarioError::Parse { path: origin, message: "the file changed its kind while loading".into() })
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

    #[test]
    fn every_family_has_its_own_name_and_one_declares_none() {
        let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
        let mut unique = names.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{names:?}");
        assert_eq!(Kind::ALL.iter().filter(|k| !k.declared()).count(), 1);
    }
}
