//! The degrees of freedom, named once. Everything else (the equations, the equilibrium, the
//! divergence check, the Python side through `DOF_NAMES`) refers to them by these constants.
//!
//! Frame: x horizontal and perpendicular to the elevation axis, y up (gravity along -y), z along
//! the elevation axis from the left bearing (z = -L/2) to the right one (z = +L/2). Ball angles
//! count counter-clockwise from +x, so the bottom of a bearing is at 3 pi / 2.

/// Offsets within one bearing's block of degrees of freedom.
pub const INNER_X: usize = 0;
pub const INNER_Y: usize = 1;
pub const OUTER_X: usize = 2;
pub const OUTER_Y: usize = 3;
pub const PEDESTAL_Y: usize = 4;
/// Degrees of freedom per bearing: inner race x, y (with its shaft end), outer race x, y,
/// bearing pedestal y (the pedestal has no x freedom).
pub const PER_BEARING: usize = 5;

/// The reflector rotor: translation of its centre of mass (m) ...
pub const ROTOR_X: usize = 2 * PER_BEARING;
pub const ROTOR_Y: usize = ROTOR_X + 1;
/// ... and its tilt about the centre (rad): yaw is the slope dx/dz of the shaft line, pitch the
/// slope dy/dz (positive when the right end is higher).
pub const ROTOR_YAW: usize = ROTOR_X + 2;
pub const ROTOR_PITCH: usize = ROTOR_X + 3;

pub const NDOF: usize = ROTOR_X + 4;
/// Positions, then velocities in the same order.
pub const NSTATE: usize = 2 * NDOF;

pub const DOF_NAMES: [&str; NDOF] = [
    "left_inner_x",
    "left_inner_y",
    "left_outer_x",
    "left_outer_y",
    "left_pedestal_y",
    "right_inner_x",
    "right_inner_y",
    "right_outer_x",
    "right_outer_y",
    "right_pedestal_y",
    "rotor_x",
    "rotor_y",
    "rotor_yaw",
    "rotor_pitch",
];

/// First degree of freedom of bearing `side` (0 left, 1 right).
#[inline(always)]
pub const fn bearing(side: usize) -> usize {
    PER_BEARING * side
}

/// The five degrees of freedom of bearing `side`: (inner x, inner y, outer x, outer y,
/// pedestal y).
#[inline(always)]
pub const fn bearing_dofs(side: usize) -> (usize, usize, usize, usize, usize) {
    let i = bearing(side);
    (
        i + INNER_X,
        i + INNER_Y,
        i + OUTER_X,
        i + OUTER_Y,
        i + PEDESTAL_Y,
    )
}

/// Axial position of bearing `side` relative to the rotor's centre, in units of L/2: -1 for the
/// left bearing, +1 for the right one.
#[inline(always)]
pub const fn axial_sign(side: usize) -> f64 {
    if side == 0 {
        -1.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_follow_the_offsets() {
        for side in 0..2 {
            let name = ["left", "right"][side];
            let b = bearing(side);
            assert_eq!(DOF_NAMES[b + INNER_X], format!("{name}_inner_x"));
            assert_eq!(DOF_NAMES[b + INNER_Y], format!("{name}_inner_y"));
            assert_eq!(DOF_NAMES[b + OUTER_X], format!("{name}_outer_x"));
            assert_eq!(DOF_NAMES[b + OUTER_Y], format!("{name}_outer_y"));
            assert_eq!(DOF_NAMES[b + PEDESTAL_Y], format!("{name}_pedestal_y"));
        }
        assert_eq!(DOF_NAMES[ROTOR_X], "rotor_x");
        assert_eq!(DOF_NAMES[ROTOR_PITCH], "rotor_pitch");
        assert_eq!(NDOF, DOF_NAMES.len());
    }
}
