//! Start and end G-code templates.
//!
//! Placeholders are `{name}` or PrusaSlicer's `[name]`, where name is a settings key
//! (`temperature`, `first_layer_temperature`, `bed_temperature`, `first_layer_bed_temperature`,
//! `layer_height`, `nozzle_diameter`, ...) or one of the derived values `bed_size_x`,
//! `bed_size_y`, `bed_center_x`, `bed_center_y`, `bed_min_x`, `bed_min_y`, `model_name`,
//! `first_layer_speed_mm_min`, `travel_speed_mm_min`. An unknown name, or an expression such as
//! `{if ...}`, is an error naming it; nothing is guessed.

use crate::config::Settings;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TemplateError {
    #[error("{which} G-code template, line {line}: unknown placeholder `{name}`")]
    Unknown {
        which: &'static str,
        line: usize,
        name: String,
    },
    #[error("{which} G-code template, line {line}: unclosed `{open}`")]
    Unclosed {
        which: &'static str,
        line: usize,
        open: char,
    },
    #[error("bed_shape `{0}` is not a list of XxY points")]
    BedShape(String),
}

/// Bed outline points from PrusaSlicer's "x0xy0,x1xy1,..." form.
pub fn bed_points(shape: &str) -> Result<Vec<(f64, f64)>, TemplateError> {
    let bad = || TemplateError::BedShape(shape.to_string());
    let mut pts = Vec::new();
    for p in shape.split(',') {
        let (x, y) = p.trim().split_once('x').ok_or_else(bad)?;
        let x: f64 = x.trim().parse().map_err(|_| bad())?;
        let y: f64 = y.trim().parse().map_err(|_| bad())?;
        if !x.is_finite() || !y.is_finite() {
            return Err(bad());
        }
        pts.push((x, y));
    }
    if pts.len() < 3 {
        return Err(bad());
    }
    Ok(pts)
}

fn number(v: f64) -> String {
    super::format::fixed(v, 4).0
}

/// The value of placeholder `name`, if it is one.
fn lookup(name: &str, s: &Settings, model_name: &str) -> Option<String> {
    let bed = bed_points(&s.bed_shape).ok();
    let bb = bed.map(|pts| {
        let mut b = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in pts {
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        }
        b
    });
    let derived = match name {
        "bed_size_x" => bb.map(|b| number(b.2 - b.0)),
        "bed_size_y" => bb.map(|b| number(b.3 - b.1)),
        "bed_center_x" => bb.map(|b| number(0.5 * (b.0 + b.2))),
        "bed_center_y" => bb.map(|b| number(0.5 * (b.1 + b.3))),
        "bed_min_x" => bb.map(|b| number(b.0)),
        "bed_min_y" => bb.map(|b| number(b.1)),
        "model_name" => Some(model_name.to_string()),
        "first_layer_speed_mm_min" => Some(number(s.first_layer_speed * 60.0)),
        "travel_speed_mm_min" => Some(number(s.travel_speed * 60.0)),
        _ => None,
    };
    if derived.is_some() {
        return derived;
    }
    let v = serde_json::to_value(s).ok()?;
    match v.get(name)? {
        serde_json::Value::Number(n) => n.as_f64().map(number),
        serde_json::Value::Bool(b) => Some(if *b { "1".into() } else { "0".into() }),
        serde_json::Value::String(t) if !t.contains('\n') => Some(t.clone()),
        _ => None,
    }
}

/// Expand the placeholders of `template` (`which` names it in errors: "start" or "end").
pub fn expand_template(
    template: &str,
    which: &'static str,
    s: &Settings,
    model_name: &str,
) -> Result<String, TemplateError> {
    let mut out = String::with_capacity(template.len() + 64);
    for (i, line) in template.lines().enumerate() {
        let ln = i + 1;
        let mut rest = line;
        // Placeholders inside comments are left alone.
        let (code, comment) = match rest.find(';') {
            Some(k) => (&rest[..k], &rest[k..]),
            None => (rest, ""),
        };
        rest = code;
        while let Some(k) = rest.find(['{', '[']) {
            out.push_str(&rest[..k]);
            let open = rest.as_bytes()[k] as char;
            let close = if open == '{' { '}' } else { ']' };
            let tail = &rest[k + 1..];
            let end = tail.find(close).ok_or(TemplateError::Unclosed {
                which,
                line: ln,
                open,
            })?;
            let name = tail[..end].trim();
            let val = lookup(name, s, model_name).ok_or_else(|| TemplateError::Unknown {
                which,
                line: ln,
                name: name.to_string(),
            })?;
            out.push_str(&val);
            rest = &tail[end + 1..];
        }
        out.push_str(rest);
        out.push_str(comment);
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_expand_and_unknowns_are_errors() {
        let s = Settings {
            first_layer_bed_temperature: 65.0,
            ..Settings::default()
        };
        let t = "M190 S{first_layer_bed_temperature} ; bed {x}\nM109 S[first_layer_temperature]\nG1 X{bed_center_x} Y{bed_size_y}\n";
        let e = expand_template(t, "start", &s, "part").unwrap();
        assert_eq!(e, "M190 S65 ; bed {x}\nM109 S210\nG1 X100 Y200\n");
        let err = expand_template("G28\nM104 S{nozzle_temp}\n", "start", &s, "p").unwrap_err();
        assert_eq!(
            err,
            TemplateError::Unknown {
                which: "start",
                line: 2,
                name: "nozzle_temp".into()
            }
        );
        assert!(matches!(
            expand_template("M104 S{temperature\n", "end", &s, "p"),
            Err(TemplateError::Unclosed { line: 1, .. })
        ));
        assert!(expand_template("{if a}\n", "start", &s, "p").is_err());
    }
}
