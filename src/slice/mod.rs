//! Plane sections of B-rep solids: exact contours per layer.
