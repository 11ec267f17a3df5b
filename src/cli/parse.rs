//! The `--set` values of `run` (one setting) and `sweep` (an axis's list), read as TOML.

/// `PATH=VALUE` of `run --set`, the value read as TOML (a bare word as a string).
pub fn parse_setting(text: &str) -> Result<(String, toml::Value), String> {
    let (path, value) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}' must be PATH=VALUE, e.g. mppi.temperature=1.0"))?;
    let (path, value) = (path.trim(), value.trim());
    // A bare word (a name such as `independent`) is a string; anything else must be exactly one
    // TOML value.
    if !value.is_empty()
        && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && value.starts_with(|c: char| c.is_ascii_alphabetic())
        && !matches!(value, "true" | "false" | "inf" | "nan")
    {
        return Ok((path.to_string(), toml::Value::String(value.to_string())));
    }
    let mut table = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .map_err(|e| format!("'{value}' is not one TOML value: {}", e.message()))?;
    match (table.remove("v"), table.is_empty()) {
        (Some(v), true) => Ok((path.to_string(), v)),
        _ => Err(format!("'{value}' is not one TOML value")),
    }
}

/// `--set PATH=VALUES` of a sweep: the values as a TOML list, its brackets optional; bare
/// words (names such as `independent`) are strings.
pub fn parse_axis(text: &str) -> Result<(String, toml::Value), String> {
    let (path, values) = text.split_once('=').ok_or_else(|| {
        format!("'{text}' must be PATH=VALUES, e.g. mppi.control_weight=0.05,0.08")
    })?;
    let (path, values) = (path.trim(), values.trim());
    let list = if values.starts_with('[') && values.ends_with(']') && !values.starts_with("[[") {
        // One bracketed list, unless it is a list of pairs written `[a,b],[c,d]`.
        let inner = &values[1..values.len() - 1];
        if inner.contains('[') {
            format!("[{values}]")
        } else {
            values.to_string()
        }
    } else {
        format!("[{values}]")
    };
    // Quote bare words so that `sampling=antithetic,independent` reads as names.
    let quoted: String = list
        .split(',')
        .map(|item| {
            let t = item.trim().trim_start_matches('[').trim_end_matches(']');
            let bare = !t.is_empty()
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && t.starts_with(|c: char| c.is_ascii_alphabetic())
                && !matches!(t, "true" | "false" | "inf" | "nan");
            if bare {
                item.replacen(t, &format!("\"{t}\""), 1)
            } else {
                item.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(",");
    let mut table = toml::from_str::<toml::Table>(&format!("v = {quoted}"))
        .map_err(|e| format!("'{values}' is not a list of TOML values: {}", e.message()))?;
    match table.remove("v") {
        Some(v @ toml::Value::Array(_)) if table.is_empty() => Ok((path.to_string(), v)),
        _ => Err(format!("'{values}' is not a list of TOML values")),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_axis;

    #[test]
    fn sweep_set_values_read_as_lists() {
        let v = |text: &str| parse_axis(text).unwrap().1.to_string();
        assert_eq!(v("mppi.control_weight=0.05,0.08"), "[0.05, 0.08]");
        assert_eq!(v("mppi.control_weight=[0.05,0.08]"), "[0.05, 0.08]");
        assert_eq!(
            v("mppi.kp=[1000,1000],[2000,2000]"),
            "[[1000, 1000], [2000, 2000]]"
        );
        assert_eq!(
            v("mppi.sampling=antithetic,independent"),
            "[\"antithetic\", \"independent\"]"
        );
        assert_eq!(v("plant.sensor.fresh=false,true"), "[false, true]");
        assert!(parse_axis("mppi.kp").is_err());
        assert!(parse_axis("mppi.kp=[1,").is_err());
    }
}
