//! The error every check of a configuration returns: the parameter (a scene file's key path
//! or a flag), the value and the valid range.

/// A configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {parameter} = {value}: {expected}")]
pub struct ConfigError {
    /// The parameter: a scene file's key path (`cable.cells`) or a flag (without dashes).
    pub parameter: String,
    /// The offending value, printed.
    pub value: String,
    /// The valid range or rule.
    pub expected: String,
}

/// The error for `parameter` at `value`, with the rule it breaks.
pub fn bad(parameter: impl Into<String>, value: impl ToString, expected: impl ToString) -> ConfigError {
    ConfigError { parameter: parameter.into(), value: value.to_string(), expected: expected.to_string() }
}

/// A finite value in `(lo, hi]` (`lo_open`) or `[lo, hi]`.
pub fn check_range(name: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), ConfigError> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(bad(name, v, format!("expected a finite value in {l}{lo}, {hi}]")))
    }
}
