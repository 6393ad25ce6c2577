//! Reading a validated YAML document (a gripper or a cell profile): the file, the typed parse with
//! the dotted path of a bad field, then the document's own rules. Each kind of document turns a
//! [`Fault`] into its own error type, so that the message says which kind of file it was.

use std::path::Path;

use serde::de::DeserializeOwned;

/// Why a document was refused, before its kind is attached.
pub(crate) enum Fault {
    /// The file could not be read.
    Io { file: String, reason: String },
    /// The YAML did not match the format (unknown, missing or mistyped field).
    Format {
        file: String,
        field: String,
        reason: String,
    },
    /// A field parsed but its value breaks a rule.
    Invalid {
        file: String,
        field: String,
        value: String,
        reason: String,
    },
}

/// One broken rule: the field, the refused value and the rule.
pub(crate) type Broken = (String, String, String);

/// Reads `path` and parses it with [`parse`].
pub(crate) fn load<T: DeserializeOwned>(
    path: &Path,
    rules: impl Fn(&T) -> Result<(), Broken>,
) -> Result<T, Fault> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Fault::Io {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    parse(&text, &file, rules)
}

/// Parses YAML `text` into `T`, then checks its `rules`; `source` names it in errors.
pub(crate) fn parse<T: DeserializeOwned>(
    text: &str,
    source: &str,
    rules: impl Fn(&T) -> Result<(), Broken>,
) -> Result<T, Fault> {
    let deserializer = serde_yaml_ng::Deserializer::from_str(text);
    let doc: T = serde_path_to_error::deserialize(deserializer).map_err(|e| Fault::Format {
        file: source.to_string(),
        field: e.path().to_string(),
        reason: e.inner().to_string(),
    })?;
    rules(&doc).map_err(|(field, value, reason)| Fault::Invalid {
        file: source.to_string(),
        field,
        value,
        reason,
    })?;
    Ok(doc)
}
