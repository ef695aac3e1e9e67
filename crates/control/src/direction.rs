//! The travel direction around the pocket, and the tangent it takes from a wall normal.

use nalgebra::Vector2;

/// Which way the tool travels around the pocket, seen from +z of the task frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TravelDirection {
    /// Counter-clockwise: the wall is on the tool's right.
    CounterClockwise,
    /// Clockwise: the wall is on the tool's left.
    Clockwise,
}

impl TravelDirection {
    /// The travel tangent for a wall normal `n` (unit, pointing from the wall into the
    /// pocket): `n` turned by −90° counter-clockwise, +90° clockwise.
    pub fn tangent(self, n: Vector2<f64>) -> Vector2<f64> {
        match self {
            Self::CounterClockwise => Vector2::new(n.y, -n.x),
            Self::Clockwise => Vector2::new(-n.y, n.x),
        }
    }
}
