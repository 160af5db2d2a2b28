//! JSON values of a plan read as `gcs-scripts/uauv/mission.py` reads them: numbers (a boolean is
//! no number), `null` parameters as NaN, Python's truthiness where the reader tests a value, and
//! values shown in messages as Python shows them (`repr`), so both readers' errors read alike.

use anyhow::bail;
use serde_json::{Map, Value};

/// An empty JSON object, for `it.get(KEY) or {}`.
pub static EMPTY: std::sync::LazyLock<Map<String, Value>> = std::sync::LazyLock::new(Map::new);

/// A number (mission.py's `_num`): `what: expected a number, got V` otherwise.
pub fn num(v: Option<&Value>, what: &str) -> anyhow::Result<f64> {
    match v.and_then(Value::as_f64) {
        Some(x) => Ok(x),
        None => bail!("{what}: expected a number, got {}", repr(v)),
    }
}

/// A parameter that may be `null` (NaN: not set, as QGroundControl uploads it; `_opt`).
pub fn opt(v: Option<&Value>, what: &str) -> anyhow::Result<f64> {
    match v {
        Some(Value::Null) | None => Ok(f64::NAN),
        _ => num(v, what),
    }
}

/// Python's truth value of a JSON value (a missing one is false).
pub fn truthy(v: Option<&Value>) -> bool {
    match v {
        None | Some(Value::Null) => false,
        Some(Value::Bool(b)) => *b,
        Some(Value::Number(n)) => n.as_f64().is_some_and(|x| x != 0.0),
        Some(Value::String(s)) => !s.is_empty(),
        Some(Value::Array(a)) => !a.is_empty(),
        Some(Value::Object(o)) => !o.is_empty(),
    }
}

/// `v == n` as Python compares a JSON value with a whole number (1 == 1.0).
pub fn equals(v: Option<&Value>, n: f64) -> bool {
    v.and_then(Value::as_f64) == Some(n)
}

/// `obj.get(key) or {}` for a value that must be an object when it is given: the object, the
/// empty one when the value is missing or false, None when it is something else.
pub fn object_or_empty<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
) -> Option<&'a Map<String, Value>> {
    match obj.get(key) {
        v if !truthy(v) => Some(&EMPTY),
        Some(Value::Object(o)) => Some(o),
        _ => None,
    }
}

/// `obj.get(key) or []`: the list, the empty one when missing or false, None when it is
/// something else.
pub fn list_or_empty<'a>(obj: &'a Map<String, Value>, key: &str) -> Option<&'a [Value]> {
    match obj.get(key) {
        v if !truthy(v) => Some(&[]),
        Some(Value::Array(a)) => Some(a),
        _ => None,
    }
}

/// Python's `repr` of a JSON value (`None` when missing).
pub fn repr(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "None".into(),
        Some(Value::Bool(true)) => "True".into(),
        Some(Value::Bool(false)) => "False".into(),
        Some(Value::Number(n)) => n.to_string(),
        Some(Value::String(s)) => format!("'{s}'"),
        Some(Value::Array(a)) => {
            let parts: Vec<String> = a.iter().map(|x| repr(Some(x))).collect();
            format!("[{}]", parts.join(", "))
        }
        Some(Value::Object(o)) => {
            let parts: Vec<String> = o
                .iter()
                .map(|(k, x)| format!("'{k}': {}", repr(Some(x))))
                .collect();
            format!("{{{}}}", parts.join(", "))
        }
    }
}

/// Python's `str` of a JSON value: a string as itself, anything else as its `repr`.
pub fn text(v: Option<&Value>) -> String {
    match v {
        Some(Value::String(s)) => s.clone(),
        _ => repr(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn values_read_and_shown_as_python_does() {
        let v = json!([1, 2.5, null, true, "a", {"k": []}]);
        assert_eq!(repr(Some(&v)), "[1, 2.5, None, True, 'a', {'k': []}]");
        assert_eq!(text(Some(&json!("survey"))), "survey");
        assert_eq!(num(Some(&json!(3)), "w").unwrap(), 3.0);
        let e = num(Some(&json!(true)), "item 0 x").unwrap_err().to_string();
        assert_eq!(e, "item 0 x: expected a number, got True");
        assert!(opt(Some(&Value::Null), "p").unwrap().is_nan());
        assert!(opt(Some(&json!("1")), "p").is_err());
        for (v, t) in [
            (json!(0), false),
            (json!(0.5), true),
            (json!(""), false),
            (json!([]), false),
            (json!({}), false),
            (json!({"a": 1}), true),
        ] {
            assert_eq!(truthy(Some(&v)), t, "{v}");
        }
        assert!(!truthy(None) && equals(Some(&json!(1.0)), 1.0) && !equals(None, 1.0));
        let o = json!({"a": 0, "b": [1], "c": 5});
        let o = o.as_object().unwrap();
        assert_eq!(list_or_empty(o, "a"), Some(&[][..]));
        assert_eq!(list_or_empty(o, "b").map(<[Value]>::len), Some(1));
        assert_eq!(list_or_empty(o, "c"), None);
        assert!(object_or_empty(o, "missing").is_some_and(Map::is_empty));
        assert!(object_or_empty(o, "c").is_none());
    }
}
