//! The config tables Python passes in, as TOML text or as JSON (what `json.dumps` makes of a
//! dict), parsed into the ficl crates' own config structs.
//!
//! Both formats go through serde into the same structs, so a dict and a TOML document with the
//! same content build the same thing, and a misspelt field is an error that names it (the
//! structs deny unknown fields). Which tables a caller may give is the caller's type: the
//! environment takes `[drone]`, `[render]` and `[curriculum]`; the teacher `[curriculum]` and
//! `[teacher]`, like `ficl teacher replay` (a run's whole `config.toml` works there).

use pyo3::exceptions::PyValueError;
use pyo3::PyResult;
use serde::de::DeserializeOwned;

/// A config document: TOML text, or JSON text from a Python dict.
pub enum Document<'a> {
    Toml(&'a str),
    Json(&'a str),
}

/// Parses `doc` into `T`; errors are `ValueError("invalid {what}: …")`.
pub fn parse<T: DeserializeOwned>(doc: Document<'_>, what: &str) -> PyResult<T> {
    match doc {
        Document::Toml(text) => toml::from_str(text).map_err(|e| {
            PyValueError::new_err(format!("invalid {what}: {}", e.to_string().trim_end()))
        }),
        Document::Json(text) => serde_json::from_str(text).map_err(|e| {
            // serde_json adds "at line 1 column N", meaningless for a dict.
            let s = e.to_string();
            let s = s.rfind(" at line ").map_or(s.as_str(), |i| &s[..i]);
            PyValueError::new_err(format!("invalid {what}: {s}"))
        }),
    }
}

/// The one document of `toml` and `json` that is given (`None` when neither is).
pub fn document<'a>(
    toml: Option<&'a str>,
    json: Option<&'a str>,
) -> PyResult<Option<Document<'a>>> {
    match (toml, json) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(
            "give the config as TOML text or as a dict, not both",
        )),
        (Some(t), None) => Ok(Some(Document::Toml(t))),
        (None, Some(j)) => Ok(Some(Document::Json(j))),
        (None, None) => Ok(None),
    }
}
