//! Method settings given on top of a demo's: `SECTION.FIELD=VALUE`, with SECTION one of the demo
//! file's `[interface]`, `[objective]`, `[rina]`, `[dina]` or `[score]` tables and VALUE a TOML value
//! (`dina.starts=3`, `objective.max_itf_points=2000`). The eval variants `NAME@KEY=VALUE,...`
//! use them to compare settings on one benchmark. Checked as the demo file's own fields are.

use super::limits::LimitError;
use super::Demo;
use serde::{de::DeserializeOwned, Serialize};

/// Why a `SECTION.FIELD=VALUE` setting was refused. Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    #[error("'{0}': a setting is SECTION.FIELD=VALUE, e.g. dina.starts=3")]
    NoEquals(String),
    #[error("'{0}': name the section and the field, e.g. dina.starts")]
    NoField(String),
    #[error("'{text}': the value '{value}' is not a TOML value (a number, true/false or a quoted string)")]
    NotToml { text: String, value: String },
    #[error("'{text}': {value} is beyond any whole number a setting can take (at most {}, and each setting's range is smaller)", i64::MAX)]
    TooLarge { text: String, value: String },
    #[error("'{section}.{field}': no section '{section}'; the sections are interface, objective, rina, dina, score")]
    NoSection { section: String, field: String },
    #[error("'{name}': no such setting; [{section}] has {}", .known.join(", "))]
    NoSetting { name: String, section: String, known: Vec<String> },
    /// The section's settings could not be written as TOML to set the field.
    #[error("{name}: {error}")]
    Section { name: String, error: toml::ser::Error },
    /// A value of the wrong type for the setting; `message` is TOML's.
    #[error("{name} = {value}: {message}")]
    Value { name: String, value: toml::Value, message: String },
    /// The demo's settings with this one set are outside their range, the message naming this
    /// setting.
    #[error(transparent)]
    Limit(LimitError),
    /// As [`OverrideError::Limit`] for another setting than `key`, which the message adds.
    #[error("{key} = {value}: {error}")]
    LimitOf { key: String, value: toml::Value, error: LimitError },
    #[error("{section}.{field} is given twice; give each setting once")]
    Twice { section: String, field: String },
}

/// One `SECTION.FIELD=VALUE` setting.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub section: String,
    pub field: String,
    pub value: toml::Value,
}

impl Override {
    /// Parses `SECTION.FIELD=VALUE` and checks it against the defaults of that section.
    pub fn parse(text: &str) -> Result<Self, OverrideError> {
        let (key, value) = text.split_once('=').ok_or_else(|| OverrideError::NoEquals(text.into()))?;
        let (section, field) = key.trim().split_once('.').ok_or_else(|| OverrideError::NoField(key.into()))?;
        let value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| {
                let digits = value.trim().trim_start_matches(['+', '-']);
                let whole = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit());
                if whole && digits.parse::<u128>().map_or(true, |v| v > i64::MAX as u128) {
                    OverrideError::TooLarge { text: text.into(), value: value.trim().into() }
                } else {
                    OverrideError::NotToml { text: text.into(), value: value.into() }
                }
            })?;
        let o = Self { section: section.into(), field: field.into(), value };
        // Checked once against the defaults, so a typo fails before any run.
        o.apply(&mut builtin())?;
        Ok(o)
    }

    /// Sets the field on `demo`, then checks the demo's settings as its file would be.
    pub fn apply(&self, demo: &mut Demo) -> Result<(), OverrideError> {
        match self.section.as_str() {
            "interface" => demo.interface = self.set(&demo.interface)?,
            "objective" => demo.objective = self.set(&demo.objective)?,
            "rina" => demo.rina = self.set(&demo.rina)?,
            "dina" => demo.dina = self.set(&demo.dina)?,
            "score" => demo.score = self.set(&demo.score)?,
            s => return Err(OverrideError::NoSection { section: s.into(), field: self.field.clone() }),
        }
        // The check names this setting when it is the one outside its range; else says which.
        let key = format!("{}.{}", self.section, self.field);
        demo.check().map_err(|error| {
            if error.setting().starts_with(&key) {
                OverrideError::Limit(error)
            } else {
                OverrideError::LimitOf { key, value: self.value.clone(), error }
            }
        })
    }

    /// The section with this field set, through its TOML form (so the field's name and type are
    /// checked by the same code that reads demo files).
    fn set<T: Serialize + DeserializeOwned>(&self, section: &T) -> Result<T, OverrideError> {
        let name = format!("{}.{}", self.section, self.field);
        let mut table =
            toml::Table::try_from(section).map_err(|error| OverrideError::Section { name: name.clone(), error })?;
        if !table.contains_key(&self.field) {
            let known = table.keys().cloned().collect();
            return Err(OverrideError::NoSetting { name, section: self.section.clone(), known });
        }
        table.insert(self.field.clone(), self.value.clone());
        toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| OverrideError::Value {
            name,
            value: self.value.clone(),
            message: e.message().into(),
        })
    }
}

/// The built-in demo, whose settings are the defaults.
fn builtin() -> Demo {
    Demo::parse(super::BUILTIN_DEMO, std::path::Path::new("builtin:demo")).expect("the built-in demo parses")
}

/// Parses a comma-separated list of settings; a setting given twice is refused (which one was
/// meant?).
pub fn parse_list(text: &str) -> Result<Vec<Override>, OverrideError> {
    let list: Vec<Override> =
        text.split(',').filter(|s| !s.trim().is_empty()).map(Override::parse).collect::<Result<_, _>>()?;
    for (i, o) in list.iter().enumerate() {
        if list[..i].iter().any(|p| (&p.section, &p.field) == (&o.section, &o.field)) {
            return Err(OverrideError::Twice { section: o.section.clone(), field: o.field.clone() });
        }
    }
    Ok(list)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_a_field_and_checks_it() {
        let mut demo = builtin();
        Override::parse("dina.starts=3").unwrap().apply(&mut demo).unwrap();
        assert_eq!(demo.dina.starts, 3);
        let list = parse_list("objective.max_itf_points=2000,objective.lambda=1.5").unwrap();
        for o in &list {
            o.apply(&mut demo).unwrap();
        }
        assert_eq!((demo.objective.max_itf_points, demo.objective.weights.lambda), (2000, 1.5));
    }

    #[test]
    fn refuses_what_a_demo_file_would() {
        for (text, says) in [
            ("dina.start=3", "no such setting"),
            ("dina.starts=0", "at least 1"),
            ("dina.starts=three", "not a TOML value"),
            ("score.samples=18446744073709551616", "beyond any whole number"),
            ("dina.starts=0123", "not a TOML value"),
            ("dina.starts=1.5", "dina.starts"),
            ("hand.starts=1", "no section"),
            ("starts=1", "name the section"),
            ("dina.starts", "SECTION.FIELD=VALUE"),
        ] {
            let e = Override::parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }
}
