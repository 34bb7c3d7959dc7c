//! A loaded model: distinct parts, their placements, and what the loader noticed.

use super::frame::Transform;
use super::topology::{Instance, Part, Solid};

#[derive(Clone, Debug, Default)]
pub struct Model {
    /// The file it came from.
    pub source: String,
    pub schema: String,
    pub originating_system: String,
    /// Length unit the file was written in ("mm", "inch", ...); geometry is in mm regardless.
    pub file_unit: String,
    /// Millimetres per file length unit.
    pub unit_mm: f64,
    pub parts: Vec<Part>,
    pub instances: Vec<Instance>,
    /// Problems that did not stop the load, each naming its entity.
    pub warnings: Vec<String>,
    /// Faces (ADVANCED_FACE, FACE_SURFACE, ...) in the file.
    pub file_faces: usize,
    /// Faces loaded into solids.
    pub loaded_faces: usize,
}

impl Model {
    /// Every solid of every instance, in model coordinates: (instance index, solid).
    pub fn placed_solids(&self) -> Vec<(usize, Solid)> {
        let mut out = Vec::new();
        for (i, inst) in self.instances.iter().enumerate() {
            for s in &self.parts[inst.part].solids {
                if inst.transform.is_identity() {
                    out.push((i, s.clone()));
                } else {
                    out.push((i, s.transformed(&inst.transform)));
                }
            }
        }
        out
    }
    /// Instances of part `p`.
    pub fn instances_of(&self, p: usize) -> impl Iterator<Item = &super::topology::Instance> {
        self.instances.iter().filter(move |i| i.part == p)
    }
    pub fn identity_instance(part: usize, path: String) -> super::topology::Instance {
        super::topology::Instance {
            part,
            transform: Transform::IDENTITY,
            path,
        }
    }
}
