//! `FidelityLevels`: the camera's fidelity levels as data — named render profiles, the
//! `[render.levels.<name>]` tables of a run config.
//!
//! Three levels ship (`LF1`, `LF2`, `HF`: [`FidelityProfile::lf1`], `lf2`, `hf`). A table
//! naming a shipped level overrides only the fields it gives; a table with a new name adds a
//! level, its unnamed fields taken from HF. Levels keep the shipped order (cheapest first),
//! new levels following in name order. A curriculum refers to levels by name (any case), so a
//! fourth level is config entries — its profile here, its row in a cost table — and no code.

use std::fmt;

use ficl_render::FidelityProfile;
use serde::de::{DeserializeSeed, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Named render profiles, in order; names are unique ignoring case.
#[derive(Clone, Debug, PartialEq)]
pub struct FidelityLevels(Vec<(String, FidelityProfile)>);

impl Default for FidelityLevels {
    fn default() -> Self {
        FidelityLevels(vec![
            ("LF1".into(), FidelityProfile::lf1()),
            ("LF2".into(), FidelityProfile::lf2()),
            ("HF".into(), FidelityProfile::hf()),
        ])
    }
}

impl FidelityLevels {
    /// The level names, in order.
    pub fn names(&self) -> Vec<String> {
        self.0.iter().map(|(n, _)| n.clone()).collect()
    }

    /// The profile of level `name` (case-insensitive).
    pub fn get(&self, name: &str) -> Option<&FidelityProfile> {
        self.0
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, p)| p)
    }

    fn get_mut(&mut self, name: &str) -> Option<&mut FidelityProfile> {
        self.0
            .iter_mut()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, p)| p)
    }

    /// `(name, profile)` pairs in order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &FidelityProfile)> {
        self.0.iter().map(|(n, p)| (n.as_str(), p))
    }

    /// Sets level `name` (replacing one of that name, or appending a new one).
    pub fn set(&mut self, name: &str, profile: FidelityProfile) {
        match self.get_mut(name) {
            Some(p) => *p = profile,
            None => self.0.push((name.to_string(), profile)),
        }
    }
}

impl Serialize for FidelityLevels {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (name, profile) in &self.0 {
            map.serialize_entry(name, profile)?;
        }
        map.end()
    }
}

/// Deserializes one profile table over a base profile (partial tables).
struct Over(FidelityProfile);

impl<'de> DeserializeSeed<'de> for Over {
    type Value = FidelityProfile;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<FidelityProfile, D::Error> {
        FidelityProfile::deserialize_over(self.0, d)
    }
}

impl<'de> Deserialize<'de> for FidelityLevels {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Levels;
        impl<'de> Visitor<'de> for Levels {
            type Value = FidelityLevels;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of fidelity levels, each a table of render profile fields")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<FidelityLevels, A::Error> {
                let mut levels = FidelityLevels::default();
                let mut added: Vec<(String, FidelityProfile)> = Vec::new();
                let mut seen: Vec<String> = Vec::new();
                while let Some(name) = map.next_key::<String>()? {
                    if name.is_empty() {
                        return Err(serde::de::Error::custom("a fidelity level needs a name"));
                    }
                    if seen.iter().any(|s| s.eq_ignore_ascii_case(&name)) {
                        return Err(serde::de::Error::custom(format!(
                            "fidelity level {name:?} is given twice (names ignore case)"
                        )));
                    }
                    seen.push(name.clone());
                    let base = levels.get(&name).copied().unwrap_or_default();
                    let profile = map.next_value_seed(Over(base))?;
                    match levels.get_mut(&name) {
                        Some(p) => *p = profile,
                        None => added.push((name, profile)),
                    }
                }
                added.sort_by(|a, b| a.0.cmp(&b.0));
                levels.0.extend(added);
                Ok(levels)
            }
        }
        d.deserialize_map(Levels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_levels_in_order_and_overrides_are_partial() {
        let d = FidelityLevels::default();
        assert_eq!(d.names(), ["LF1", "LF2", "HF"]);
        assert_eq!(d.get("lf2"), Some(&FidelityProfile::lf2()));
        let l: FidelityLevels =
            toml::from_str("[lf1]\ndraw_distance = 90.0\n[MF]\nmax_detail = 1").unwrap();
        assert_eq!(l.names(), ["LF1", "LF2", "HF", "MF"], "a new level follows");
        assert_eq!(
            l.get("LF1"),
            Some(&FidelityProfile {
                draw_distance: 90.0,
                ..FidelityProfile::lf1()
            })
        );
        assert_eq!(
            l.get("mf"),
            Some(&FidelityProfile {
                max_detail: 1,
                ..FidelityProfile::hf()
            }),
            "a new level starts from HF"
        );
    }

    #[test]
    fn round_trip_and_errors() {
        let mut l = FidelityLevels::default();
        l.set(
            "XF",
            FidelityProfile {
                fog_density: 0.0,
                ..FidelityProfile::hf()
            },
        );
        let text = toml::to_string(&l).unwrap();
        let back: FidelityLevels = toml::from_str(&text).unwrap();
        assert_eq!(back, l);
        let e = toml::from_str::<FidelityLevels>("[LF1]\ndraw_distanc = 9.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("draw_distanc"), "{e}");
        let e = toml::from_str::<FidelityLevels>("[MF]\n[mf]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("given twice"), "{e}");
    }
}
