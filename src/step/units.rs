//! Length and plane-angle units of a representation context.

use super::access::{Access, Ent, as_real};
use super::error::Result;
use super::part21::Param;

/// Smallest and largest length unit accepted (mm): a micrometre to a kilometre. Beyond, a part is
/// either below any printable layer (PICO metres) or beyond the geometry sanity bounds.
pub const MIN_UNIT_MM: f64 = 1e-3;
pub const MAX_UNIT_MM: f64 = 1e6;

/// Units in which a representation's numbers are written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// Millimetres per length unit.
    pub mm: f64,
    /// Radians per plane-angle unit.
    pub rad: f64,
    /// Name of the length unit for `inspect` ("mm", "m", "inch", ...).
    pub length_name: &'static str,
    /// False when the context declared no length unit (millimetres assumed).
    pub declared: bool,
}

impl Default for Units {
    fn default() -> Units {
        Units {
            mm: 1.0,
            rad: 1.0,
            length_name: "mm",
            declared: false,
        }
    }
}

fn si_prefix(p: Option<&str>) -> Option<f64> {
    Some(match p {
        None => 1.0,
        Some("EXA") => 1e18,
        Some("PETA") => 1e15,
        Some("TERA") => 1e12,
        Some("GIGA") => 1e9,
        Some("MEGA") => 1e6,
        Some("KILO") => 1e3,
        Some("HECTO") => 1e2,
        Some("DECA") => 1e1,
        Some("DECI") => 1e-1,
        Some("CENTI") => 1e-2,
        Some("MILLI") => 1e-3,
        Some("MICRO") => 1e-6,
        Some("NANO") => 1e-9,
        Some("PICO") => 1e-12,
        _ => return None,
    })
}

/// (factor to metres or radians, is_length) of a unit entity.
fn unit_factor(acc: &Access, id: u64, depth: usize) -> Result<Option<(f64, bool)>> {
    let inst = acc.inst(id, None)?;
    if depth > 8 {
        return Ok(None);
    }
    let is_length = inst.has("LENGTH_UNIT");
    let is_angle = inst.has("PLANE_ANGLE_UNIT");
    if !is_length && !is_angle {
        return Ok(None);
    }
    if let Some(rec) = inst.record("SI_UNIT") {
        let e = Ent { inst, rec };
        // SI_UNIT(prefix, name) in complex form; simple form has the dimensions first.
        let (pi, ni) = if rec.params.len() >= 3 {
            (1, 2)
        } else {
            (0, 1)
        };
        let prefix = e.enumeration(pi);
        let f = si_prefix(prefix).ok_or_else(|| e.err(format!("unknown SI prefix {prefix:?}")))?;
        let name = e.enumeration(ni).unwrap_or("");
        return Ok(match name {
            "METRE" => Some((f, true)),
            "RADIAN" => Some((f, false)),
            _ => None,
        });
    }
    if let Some(rec) = inst.record("CONVERSION_BASED_UNIT") {
        let e = Ent { inst, rec };
        let m = e.refr(1, "conversion factor")?;
        let me = acc.ent(m, Some(&e))?;
        let v = as_real(me.param(0)?).ok_or_else(|| me.err("value must be a number"))?;
        let base = me.refr(1, "unit")?;
        if let Some((bf, bl)) = unit_factor(acc, base, depth + 1)? {
            return Ok(Some((v * bf, bl)));
        }
        // Unresolvable base: fall back on the name.
        let name = e.string(0).to_ascii_uppercase();
        return Ok(match name.as_str() {
            "INCH" => Some((0.0254, true)),
            "FOOT" => Some((0.3048, true)),
            "DEGREE" => Some((std::f64::consts::PI / 180.0, false)),
            _ => None,
        });
    }
    Ok(None)
}

fn length_name(mm: f64) -> &'static str {
    let near = |x: f64| (mm / x - 1.0).abs() < 1e-6;
    if near(1.0) {
        "mm"
    } else if near(10.0) {
        "cm"
    } else if near(1000.0) {
        "m"
    } else if near(25.4) {
        "inch"
    } else if near(304.8) {
        "foot"
    } else if near(1e-3) {
        "um"
    } else {
        "other"
    }
}

/// Units of a representation context (GLOBAL_UNIT_ASSIGNED_CONTEXT).
pub fn context_units(acc: &Access, ctx: u64) -> Result<Units> {
    let inst = acc.inst(ctx, None)?;
    let mut u = Units::default();
    if let Some(rec) = inst.record("GLOBAL_UNIT_ASSIGNED_CONTEXT") {
        let e = Ent { inst, rec };
        // complex form: GLOBAL_UNIT_ASSIGNED_CONTEXT((units)); simple form has name, type first
        let idx = rec
            .params
            .iter()
            .position(|p| matches!(p, Param::List(_)))
            .unwrap_or(0);
        for id in e.refs(idx, "units")? {
            if let Some((f, is_len)) = unit_factor(acc, id, 0)? {
                if is_len {
                    u.mm = f * 1000.0;
                    u.length_name = length_name(u.mm);
                    u.declared = true;
                } else {
                    u.rad = f;
                }
            }
        }
    }
    if u.mm.is_finite() && u.mm > 0.0 && !(MIN_UNIT_MM..=MAX_UNIT_MM).contains(&u.mm) {
        return Err(super::error::StepError::new(
            Some(ctx),
            Some(inst.line),
            format!(
                "length unit of {} mm is outside {MIN_UNIT_MM} mm to {MAX_UNIT_MM:e} mm (a corrupt unit? a part in it would not slice)",
                u.mm
            ),
        ));
    }
    if !(u.mm.is_finite() && u.mm > 0.0) {
        return Err(super::error::StepError::new(
            Some(ctx),
            Some(inst.line),
            format!("length unit factor {} is not a positive number", u.mm),
        ));
    }
    if !(u.rad.is_finite() && u.rad > 0.0) {
        return Err(super::error::StepError::new(
            Some(ctx),
            Some(inst.line),
            format!("angle unit factor {} is not a positive number", u.rad),
        ));
    }
    Ok(u)
}
