//! Orthonormal frames (AXIS2_PLACEMENT_3D) and rigid transforms (assembly placements).

use truck_base::cgmath64::{InnerSpace, Matrix3, Point3, Vector3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub o: Point3,
    pub x: Vector3,
    pub y: Vector3,
    pub z: Vector3,
}

impl Frame {
    pub const WORLD: Frame = Frame {
        o: Point3::new(0.0, 0.0, 0.0),
        x: Vector3::new(1.0, 0.0, 0.0),
        y: Vector3::new(0.0, 1.0, 0.0),
        z: Vector3::new(0.0, 0.0, 1.0),
    };

    /// From a location, an axis (z) and a reference direction (x), as STEP defines
    /// AXIS2_PLACEMENT_3D: x is the reference direction made perpendicular to z. Returns None when
    /// the axis is zero or the directions are not finite.
    pub fn from_axis_ref(o: Point3, axis: Option<Vector3>, refd: Option<Vector3>) -> Option<Frame> {
        let z = axis.unwrap_or(Vector3::new(0.0, 0.0, 1.0));
        if z.magnitude().is_nan()
            || z.magnitude() <= 1e-300
            || !z.x.is_finite()
            || !z.y.is_finite()
            || !z.z.is_finite()
        {
            return None;
        }
        let z = z.normalize();
        let mut x = match refd {
            Some(r) if r.x.is_finite() && r.y.is_finite() && r.z.is_finite() => r - z * r.dot(z),
            _ => Vector3::new(0.0, 0.0, 0.0),
        };
        if x.magnitude() < 1e-12 {
            // STEP: arbitrary perpendicular direction when the reference is missing or parallel.
            let t = if z.x.abs() < 0.9 {
                Vector3::new(1.0, 0.0, 0.0)
            } else {
                Vector3::new(0.0, 1.0, 0.0)
            };
            x = t - z * t.dot(z);
        }
        let x = x.normalize();
        let y = z.cross(x);
        Some(Frame { o, x, y, z })
    }
    /// Local coordinates (x, y, z) of a point.
    pub fn local(&self, p: Point3) -> Vector3 {
        let d = p - self.o;
        Vector3::new(d.dot(self.x), d.dot(self.y), d.dot(self.z))
    }
    pub fn global(&self, l: Vector3) -> Point3 {
        self.o + self.x * l.x + self.y * l.y + self.z * l.z
    }
    pub fn transformed(&self, t: &Transform) -> Frame {
        Frame {
            o: t.point(self.o),
            x: t.vector(self.x),
            y: t.vector(self.y),
            z: t.vector(self.z),
        }
    }
}

/// Rigid motion p -> R p + t (R orthonormal), possibly with a uniform scale folded into R for
/// unit conversion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub r: Matrix3,
    pub t: Vector3,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        t: Vector3::new(0.0, 0.0, 0.0),
    };
    /// The motion taking the world frame onto `f`: local coordinates in f -> global.
    pub fn from_frame(f: &Frame) -> Transform {
        Transform {
            r: Matrix3::from_cols(f.x, f.y, f.z),
            t: Vector3::new(f.o.x, f.o.y, f.o.z),
        }
    }
    pub fn point(&self, p: Point3) -> Point3 {
        let v = self.r * Vector3::new(p.x, p.y, p.z) + self.t;
        Point3::new(v.x, v.y, v.z)
    }
    pub fn vector(&self, v: Vector3) -> Vector3 {
        self.r * v
    }
    /// self after other: p -> self(other(p)).
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            r: self.r * other.r,
            t: self.r * other.t + self.t,
        }
    }
    /// Inverse of a rigid motion (R orthonormal).
    pub fn inverse_rigid(&self) -> Transform {
        use truck_base::cgmath64::Matrix;
        let rt = self.r.transpose();
        Transform {
            r: rt,
            t: -(rt * self.t),
        }
    }
    /// Uniform scale factor (1 for a rigid motion).
    pub fn scale(&self) -> f64 {
        self.r.x.magnitude()
    }
    pub fn is_identity(&self) -> bool {
        *self == Transform::IDENTITY
    }
}
