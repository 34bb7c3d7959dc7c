//! Printer profiles: TOML files and `--set key=value` overrides on top of the built-in default.
//!
//! A profile is a flat TOML table of [`Settings`] keys (PrusaSlicer's names where it has one).
//! Tables (`[printer]`, `[print]`, `[filament]`) may group keys; they are flattened. Values are
//! checked key by key: an unknown key is an error that names the nearest valid key, a value of
//! the wrong type or out of range is an error that names the key and the accepted values.
//! Percentages are accepted where PrusaSlicer writes them: `fill_density = "20%"`,
//! `extrusion_width = "110%"` (of the nozzle diameter), `infill_overlap = "15%"`.

use super::Settings;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a setting's value came from.
#[derive(Clone, Debug, PartialEq)]
pub enum SettingSource {
    Default,
    Profile(PathBuf),
    CommandLine,
}

impl std::fmt::Display for SettingSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SettingSource::Default => write!(f, "default"),
            SettingSource::Profile(p) => write!(f, "{}", p.display()),
            SettingSource::CommandLine => write!(f, "--set"),
        }
    }
}

/// Effective settings and the source of each key.
#[derive(Clone, Debug)]
pub struct Profile {
    pub settings: Settings,
    pub sources: BTreeMap<String, SettingSource>,
}

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("{path}: cannot read: {err}")]
    Read { path: String, err: std::io::Error },
    #[error("{path}: not valid TOML: {err}")]
    Syntax { path: String, err: String },
    #[error("{origin}: unknown setting `{key}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey {
        origin: String,
        key: String,
        suggestion: Option<String>,
    },
    #[error("{origin}: setting `{key}`: {why}")]
    BadValue {
        origin: String,
        key: String,
        why: String,
    },
    #[error("--set `{0}`: expected key=value")]
    BadSet(String),
}

fn defaults_table() -> toml::Table {
    match toml::Value::try_from(Settings::default()) {
        Ok(toml::Value::Table(t)) => t,
        _ => unreachable!("Settings serialises to a table"),
    }
}

/// All valid keys.
pub fn setting_keys() -> Vec<String> {
    defaults_table().keys().cloned().collect()
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The valid key nearest to `key` (edit distance, or a key containing it).
pub fn nearest_key(key: &str) -> Option<String> {
    let keys = setting_keys();
    let best = keys
        .iter()
        .map(|k| (levenshtein(key, k), k))
        .min_by_key(|(d, _)| *d)?;
    if best.0 <= (key.len() / 2).max(3) {
        return Some(best.1.clone());
    }
    keys.into_iter()
        .find(|k| k.contains(key) || key.contains(k.as_str()))
}

fn percent(v: &toml::Value) -> Option<f64> {
    let s = v.as_str()?.trim();
    let n: f64 = s.strip_suffix('%')?.trim().parse().ok()?;
    Some(n / 100.0)
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// Convert `v` to the type of the default value `d` of `key`.
fn coerce(key: &str, v: &toml::Value, d: &toml::Value, nozzle: f64) -> Result<toml::Value, String> {
    use toml::Value as V;
    let pct_keys = ["fill_density", "infill_overlap"];
    if pct_keys.contains(&key)
        && let Some(p) = percent(v)
    {
        return Ok(V::Float(p));
    }
    if key == "extrusion_width"
        && let Some(p) = percent(v)
    {
        return Ok(V::Float(p * nozzle));
    }
    match d {
        V::Float(_) => as_f64(v)
            .map(V::Float)
            .ok_or_else(|| format!("expected a number, got {v}")),
        V::Integer(_) => match v {
            V::Integer(i) if *i >= 0 => Ok(V::Integer(*i)),
            V::Float(f) if f.fract() == 0.0 && *f >= 0.0 && *f < 1e9 => Ok(V::Integer(*f as i64)),
            V::String(s) if s.trim().parse::<u32>().is_ok() => {
                Ok(V::Integer(s.trim().parse::<i64>().unwrap_or(0)))
            }
            _ => Err(format!("expected a whole number >= 0, got {v}")),
        },
        V::Boolean(_) => match v {
            V::Boolean(b) => Ok(V::Boolean(*b)),
            V::Integer(i) if *i == 0 || *i == 1 => Ok(V::Boolean(*i == 1)),
            V::String(s) if s == "true" || s == "false" || s == "1" || s == "0" => {
                Ok(V::Boolean(s == "true" || s == "1"))
            }
            _ => Err(format!("expected true or false, got {v}")),
        },
        V::String(_) => match v {
            V::String(s) => Ok(V::String(s.clone())),
            V::Integer(_) | V::Float(_) | V::Boolean(_) => Ok(V::String(v.to_string())),
            _ => Err(format!("expected a string, got {v}")),
        },
        _ => Ok(v.clone()),
    }
}

fn enum_values(key: &str) -> Option<&'static [&'static str]> {
    match key {
        "dialect" => Some(&["marlin", "arcs", "lines"]),
        "g5_feed" => Some(&["compensate", "plain"]),
        "seam" => Some(&["aligned", "nearest", "rear"]),
        "gcode_flavor" => Some(&[
            "marlin",
            "marlin2",
            "klipper",
            "reprapfirmware",
            "repetier",
            "smoothie",
            "sprinter",
            "teacup",
            "makerware",
            "sailfish",
            "mach3",
            "machinekit",
            "no-extrusion",
        ]),
        _ => None,
    }
}

/// Range checks that name the key.
fn check_ranges(s: &Settings) -> Result<(), (String, String)> {
    let bad = |k: &str, why: String| Err((k.to_string(), why));
    let pos = |k: &str, v: f64, hi: f64| -> Result<(), (String, String)> {
        if v.is_finite() && v > 0.0 && v <= hi {
            Ok(())
        } else {
            Err((k.to_string(), format!("{v} is out of range (0, {hi}]")))
        }
    };
    let nonneg = |k: &str, v: f64, hi: f64| -> Result<(), (String, String)> {
        if v.is_finite() && (0.0..=hi).contains(&v) {
            Ok(())
        } else {
            Err((k.to_string(), format!("{v} is out of range [0, {hi}]")))
        }
    };
    pos("nozzle_diameter", s.nozzle_diameter, 5.0)?;
    pos("layer_height", s.layer_height, s.nozzle_diameter)?;
    pos(
        "first_layer_height",
        s.first_layer_height,
        s.nozzle_diameter,
    )?;
    pos(
        "extrusion_width",
        s.extrusion_width,
        5.0 * s.nozzle_diameter,
    )?;
    pos("filament_diameter", s.filament_diameter, 10.0)?;
    pos("filament_density", s.filament_density, 30.0)?;
    pos("max_print_height", s.max_print_height, 10_000.0)?;
    nonneg("fill_density", s.fill_density, 1.0)?;
    if !(0.0..1.0).contains(&s.infill_overlap) {
        return bad(
            "infill_overlap",
            format!("{} is out of range [0, 1)", s.infill_overlap),
        );
    }
    if !s.fill_angle.is_finite() {
        return bad("fill_angle", "must be a finite angle in degrees".into());
    }
    if s.perimeters > 100 {
        return bad("perimeters", format!("{} is more than 100", s.perimeters));
    }
    if s.top_solid_layers > 1000 || s.bottom_solid_layers > 1000 {
        return bad("top_solid_layers", "at most 1000 solid layers".into());
    }
    nonneg("gap_fill_min_width", s.gap_fill_min_width, 10.0)?;
    for (k, v) in [
        ("temperature", s.temperature),
        ("first_layer_temperature", s.first_layer_temperature),
        ("bed_temperature", s.bed_temperature),
        ("first_layer_bed_temperature", s.first_layer_bed_temperature),
    ] {
        nonneg(k, v, 500.0)?;
    }
    nonneg("fan_speed", s.fan_speed, 100.0)?;
    nonneg("retract_length", s.retract_length, 50.0)?;
    pos("retract_speed", s.retract_speed, 1000.0)?;
    nonneg("retract_lift", s.retract_lift, 50.0)?;
    nonneg("retract_before_travel", s.retract_before_travel, 1000.0)?;
    for (k, v) in [
        ("travel_speed", s.travel_speed),
        ("perimeter_speed", s.perimeter_speed),
        ("external_perimeter_speed", s.external_perimeter_speed),
        ("infill_speed", s.infill_speed),
        ("solid_infill_speed", s.solid_infill_speed),
        ("gap_fill_speed", s.gap_fill_speed),
        ("first_layer_speed", s.first_layer_speed),
    ] {
        pos(k, v, 2000.0)?;
    }
    pos("max_acceleration", s.max_acceleration, 1e6)?;
    pos("junction_deviation", s.junction_deviation, 10.0)?;
    if !(s.tolerance.is_finite() && (1e-6..=0.1).contains(&s.tolerance)) {
        return bad(
            "tolerance",
            format!("{} is out of range [0.000001, 0.1] mm", s.tolerance),
        );
    }
    nonneg("merge_gap", s.merge_gap, 0.5)?;
    if let Err(e) = bed_polygon(&s.bed_shape) {
        return bad("bed_shape", e);
    }
    Ok(())
}

/// The bed outline of `bed_shape` ("x0xy0,x1xy1,...", PrusaSlicer's form), at least 3 points.
pub fn bed_polygon(shape: &str) -> Result<Vec<[f64; 2]>, String> {
    let mut pts = Vec::new();
    for p in shape.split(',') {
        let p = p.trim();
        let (x, y) = p
            .split_once('x')
            .ok_or_else(|| format!("point `{p}` is not XxY (e.g. 0x0,200x0,200x200,0x200)"))?;
        let (x, y): (f64, f64) = match (x.trim().parse(), y.trim().parse()) {
            (Ok(x), Ok(y)) => (x, y),
            _ => return Err(format!("point `{p}` is not two numbers")),
        };
        if !(x.is_finite() && y.is_finite()) {
            return Err(format!("point `{p}` is not finite"));
        }
        pts.push([x, y]);
    }
    if pts.len() < 3 {
        return Err("needs at least 3 points".into());
    }
    Ok(pts)
}

/// Flatten `table` (one level of grouping tables) into (key, value) pairs.
fn flatten(table: &toml::Table, origin: &str) -> Result<Vec<(String, toml::Value)>, ProfileError> {
    let mut out = Vec::new();
    for (k, v) in table {
        match v {
            toml::Value::Table(t) => {
                for (k2, v2) in t {
                    if v2.is_table() {
                        return Err(ProfileError::BadValue {
                            origin: origin.into(),
                            key: format!("{k}.{k2}"),
                            why: "nested tables are not settings".into(),
                        });
                    }
                    out.push((k2.clone(), v2.clone()));
                }
            }
            _ => out.push((k.clone(), v.clone())),
        }
    }
    Ok(out)
}

/// Parse one `--set key=value`: the value is read as TOML when it is valid TOML, else as a string.
pub fn parse_set(s: &str) -> Result<(String, toml::Value), ProfileError> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| ProfileError::BadSet(s.into()))?;
    let (k, v) = (k.trim(), v.trim());
    if k.is_empty() {
        return Err(ProfileError::BadSet(s.into()));
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {v}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(v.into())),
        Err(_) => toml::Value::String(v.into()),
    };
    Ok((k.to_string(), value))
}

/// The effective profile: built-in default, then the profile file, then each `--set`.
pub fn load_profile(path: Option<&Path>, sets: &[String]) -> Result<Profile, ProfileError> {
    let mut entries: Vec<(String, toml::Value, SettingSource)> = Vec::new();
    if let Some(p) = path {
        let name = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|err| ProfileError::Read {
            path: name.clone(),
            err,
        })?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| ProfileError::Syntax {
            path: name.clone(),
            err: e.to_string().trim().to_string(),
        })?;
        for (k, v) in flatten(&table, &name)? {
            entries.push((k, v, SettingSource::Profile(p.to_path_buf())));
        }
    }
    for s in sets {
        let (k, v) = parse_set(s)?;
        entries.push((k, v, SettingSource::CommandLine));
    }
    apply(entries)
}

fn apply(entries: Vec<(String, toml::Value, SettingSource)>) -> Result<Profile, ProfileError> {
    let defaults = defaults_table();
    let mut table = defaults.clone();
    let mut sources: BTreeMap<String, SettingSource> = defaults
        .keys()
        .map(|k| (k.clone(), SettingSource::Default))
        .collect();
    // The nozzle diameter first: percentages of it must see the final value.
    let mut nozzle = Settings::default().nozzle_diameter;
    for (k, v, _) in &entries {
        if k == "nozzle_diameter"
            && let Some(n) = as_f64(v)
        {
            nozzle = n;
        }
    }
    for (key, v, src) in entries {
        let origin = src.to_string();
        let Some(d) = defaults.get(&key) else {
            return Err(ProfileError::UnknownKey {
                origin,
                suggestion: nearest_key(&key),
                key,
            });
        };
        let value = coerce(&key, &v, d, nozzle).map_err(|why| ProfileError::BadValue {
            origin: origin.clone(),
            key: key.clone(),
            why,
        })?;
        if let (Some(allowed), Some(s)) = (enum_values(&key), value.as_str())
            && !allowed.contains(&s)
        {
            return Err(ProfileError::BadValue {
                origin,
                key,
                why: format!("`{s}` is not one of {}", allowed.join(", ")),
            });
        }
        table.insert(key.clone(), value);
        sources.insert(key, src);
    }
    let settings: Settings =
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ProfileError::BadValue {
                origin: "profile".into(),
                key: "?".into(),
                why: e.to_string(),
            })?;
    if let Err((key, why)) = check_ranges(&settings) {
        let origin = sources
            .get(&key)
            .map(|s| s.to_string())
            .unwrap_or_else(|| "profile".into());
        return Err(ProfileError::BadValue { origin, key, why });
    }
    Ok(Profile { settings, sources })
}

/// `key = value  # source` lines of the effective settings.
pub fn show(profile: &Profile) -> String {
    let table = match toml::Value::try_from(&profile.settings) {
        Ok(toml::Value::Table(t)) => t,
        _ => return String::new(),
    };
    let mut out = String::new();
    for (k, v) in &table {
        let src = profile
            .sources
            .get(k)
            .map(|s| s.to_string())
            .unwrap_or_default();
        let val = match v {
            toml::Value::String(s) if s.contains('\n') => format!("\"{}\"", s.escape_default()),
            _ => v.to_string(),
        };
        out.push_str(&format!("{k} = {val}  # {src}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_suggests_nearest() {
        let e = load_profile(None, &["layer_heigth=0.2".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("layer_heigth") && e.contains("did you mean `layer_height`"),
            "{e}"
        );
        let e = load_profile(None, &["perimeter=3".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("`perimeters`"), "{e}");
    }

    #[test]
    fn values_are_typed_and_ranged() {
        let p = load_profile(
            None,
            &[
                "fill_density=35%".into(),
                "extrusion_width=110%".into(),
                "perimeters=3".into(),
                "dialect=arcs".into(),
            ],
        )
        .unwrap();
        assert!((p.settings.fill_density - 0.35).abs() < 1e-12);
        assert!((p.settings.extrusion_width - 0.44).abs() < 1e-12);
        assert_eq!(p.settings.perimeters, 3);
        assert_eq!(p.settings.dialect, crate::config::Dialect::Arcs);
        assert_eq!(p.sources["perimeters"], SettingSource::CommandLine);
        assert_eq!(p.sources["infill_speed"], SettingSource::Default);
        for bad in [
            "layer_height=-1",
            "layer_height=0.9",
            "dialect=gcode",
            "perimeters=two",
            "fill_density=150%",
            "bed_shape=0x0,10",
        ] {
            let e = load_profile(None, &[bad.into()]).unwrap_err().to_string();
            let key = bad.split('=').next().unwrap();
            assert!(e.contains(key), "{bad}: {e}");
        }
    }

    #[test]
    fn profile_file_groups_flatten() {
        let dir = std::env::temp_dir().join(format!("nurbslice-profile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.toml");
        std::fs::write(&f, "[printer]\nnozzle_diameter = 0.6\nbed_shape = \"0x0,250x0,250x210,0x210\"\n[print]\nlayer_height = 0.3\n").unwrap();
        let p = load_profile(Some(&f), &["layer_height=0.25".into()]).unwrap();
        assert_eq!(p.settings.nozzle_diameter, 0.6);
        assert_eq!(p.settings.layer_height, 0.25);
        assert_eq!(
            p.sources["nozzle_diameter"],
            SettingSource::Profile(f.clone())
        );
        std::fs::write(&f, "layer_height = 0.2\nfil_density = 0.3\n").unwrap();
        let e = load_profile(Some(&f), &[]).unwrap_err().to_string();
        assert!(e.contains("p.toml") && e.contains("fill_density"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
