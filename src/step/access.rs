//! Typed access to entity parameters, with errors that name the entity.

use super::error::{Result, StepError};
use super::part21::{Instance, Param, Record, StepFile};

/// An entity record being read: its instance (for id and line) and the record.
#[derive(Clone, Copy)]
pub struct Ent<'a> {
    pub inst: &'a Instance,
    pub rec: &'a Record,
}

impl<'a> Ent<'a> {
    pub fn id(&self) -> u64 {
        self.inst.id
    }
    pub fn name(&self) -> &'a str {
        &self.rec.name
    }
    pub fn err(&self, msg: impl Into<String>) -> StepError {
        StepError::new(
            Some(self.inst.id),
            Some(self.inst.line),
            format!("{}: {}", self.inst.type_name(), msg.into()),
        )
    }
    pub fn param(&self, i: usize) -> Result<&'a Param> {
        self.rec.params.get(i).ok_or_else(|| {
            self.err(format!(
                "has {} parameters, expected at least {}",
                self.rec.params.len(),
                i + 1
            ))
        })
    }
    pub fn len(&self) -> usize {
        self.rec.params.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rec.params.is_empty()
    }
    pub fn real(&self, i: usize, what: &str) -> Result<f64> {
        as_real(self.param(i)?).ok_or_else(|| {
            self.err(format!(
                "{what} (parameter {}) must be a number, found {}",
                i + 1,
                self.param(i).map(|p| p.describe()).unwrap_or_default()
            ))
        })
    }
    pub fn int(&self, i: usize, what: &str) -> Result<i64> {
        match self.param(i)? {
            Param::Int(v) => Ok(*v),
            Param::Real(r) if r.fract() == 0.0 && r.abs() < 1e15 => Ok(*r as i64),
            p => Err(self.err(format!(
                "{what} (parameter {}) must be an integer, found {}",
                i + 1,
                p.describe()
            ))),
        }
    }
    pub fn refr(&self, i: usize, what: &str) -> Result<u64> {
        match self.param(i)? {
            Param::Ref(r) => Ok(*r),
            p => Err(self.err(format!(
                "{what} (parameter {}) must be a reference, found {}",
                i + 1,
                p.describe()
            ))),
        }
    }
    pub fn opt_ref(&self, i: usize) -> Option<u64> {
        match self.rec.params.get(i) {
            Some(Param::Ref(r)) => Some(*r),
            _ => None,
        }
    }
    pub fn list(&self, i: usize, what: &str) -> Result<&'a [Param]> {
        match self.param(i)? {
            Param::List(l) => Ok(l),
            p => Err(self.err(format!(
                "{what} (parameter {}) must be a list, found {}",
                i + 1,
                p.describe()
            ))),
        }
    }
    pub fn refs(&self, i: usize, what: &str) -> Result<Vec<u64>> {
        self.list(i, what)?
            .iter()
            .map(|p| match p {
                Param::Ref(r) => Ok(*r),
                p => Err(self.err(format!(
                    "{what} (parameter {}) must hold references, found {}",
                    i + 1,
                    p.describe()
                ))),
            })
            .collect()
    }
    pub fn reals(&self, i: usize, what: &str) -> Result<Vec<f64>> {
        self.list(i, what)?
            .iter()
            .map(|p| {
                as_real(p).ok_or_else(|| {
                    self.err(format!(
                        "{what} (parameter {}) must hold numbers, found {}",
                        i + 1,
                        p.describe()
                    ))
                })
            })
            .collect()
    }
    pub fn ints(&self, i: usize, what: &str) -> Result<Vec<i64>> {
        self.list(i, what)?
            .iter()
            .map(|p| match p {
                Param::Int(v) => Ok(*v),
                p => Err(self.err(format!(
                    "{what} (parameter {}) must hold integers, found {}",
                    i + 1,
                    p.describe()
                ))),
            })
            .collect()
    }
    /// `.T.` / `.F.` (`.U.` is an error).
    pub fn boolean(&self, i: usize, what: &str) -> Result<bool> {
        match self.param(i)? {
            Param::Enum(e) if e == "T" || e == "TRUE" => Ok(true),
            Param::Enum(e) if e == "F" || e == "FALSE" => Ok(false),
            p => Err(self.err(format!(
                "{what} (parameter {}) must be .T. or .F., found {}",
                i + 1,
                p.describe()
            ))),
        }
    }
    pub fn enumeration(&self, i: usize) -> Option<&'a str> {
        match self.rec.params.get(i) {
            Some(Param::Enum(e)) => Some(e.as_str()),
            _ => None,
        }
    }
    pub fn string(&self, i: usize) -> String {
        match self.rec.params.get(i) {
            Some(Param::Str(s)) => s.clone(),
            _ => String::new(),
        }
    }
}

pub fn as_real(p: &Param) -> Option<f64> {
    match p {
        Param::Real(r) => Some(*r),
        Param::Int(i) => Some(*i as f64),
        Param::Typed(_, inner) => as_real(inner),
        _ => None,
    }
}

/// Look-ups in the file that produce entity-naming errors.
pub struct Access<'a> {
    pub file: &'a StepFile,
}

impl<'a> Access<'a> {
    pub fn inst(&self, id: u64, from: Option<&Ent>) -> Result<&'a Instance> {
        self.file.get(id).ok_or_else(|| match from {
            Some(e) => e.err(format!("refers to #{id}, which is not in the file")),
            None => StepError::new(Some(id), None, "entity is not in the file"),
        })
    }
    /// The first record of `id` (its only one for a simple instance).
    pub fn ent(&self, id: u64, from: Option<&Ent>) -> Result<Ent<'a>> {
        let inst = self.inst(id, from)?;
        let rec = inst
            .records
            .first()
            .ok_or_else(|| StepError::new(Some(id), Some(inst.line), "empty complex instance"))?;
        Ok(Ent { inst, rec })
    }
    /// The record named `name` of `id`.
    pub fn ent_named(&self, id: u64, name: &str, from: Option<&Ent>) -> Result<Ent<'a>> {
        let inst = self.inst(id, from)?;
        let rec = inst.record(name).ok_or_else(|| {
            StepError::new(
                Some(id),
                Some(inst.line),
                format!("{} is not a {name}", inst.type_name()),
            )
        })?;
        Ok(Ent { inst, rec })
    }
}
