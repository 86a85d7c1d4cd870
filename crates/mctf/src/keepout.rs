//! The own-flag keepout slide of spec §2.4 step 13, computed as the reference does.
//!
//! A player inside the keepout disc of its own (untaken) flag is moved back to where the ray
//! from its position towards its previous position leaves the disc of radius `keepout + 0.1`,
//! and its velocity keeps only the component tangent to the circle there. The reference gets
//! the tangent component by reflecting the velocity about the tangent and projecting in a
//! rotated frame; that route is kept (rather than a direct projection) so results match to
//! the last bit.

/// The keepout correction: the new (pre-move) position and the new velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeepoutSlide {
    /// Where the player is put back (on the circle of radius keepout + 0.1).
    pub pos: [f64; 2],
    /// The tangential velocity.
    pub vel: [f64; 2],
}

/// Applies the keepout correction to a player at `pos` (previous position `prev`) moving with
/// `vel`, about the flag home `center`.
pub fn slide(
    pos: [f64; 2],
    prev: [f64; 2],
    vel: [f32; 2],
    center: [f64; 2],
    keepout: f64,
) -> KeepoutSlide {
    let exit = ray_circle_exit(pos, prev, center, keepout);
    let reflected = reflect(exit, vel, center);
    let theta = rotation_from_y(center, exit);
    let mut local = rotate(reflected, -theta);
    // In the rotated frame y' points along the radius; dropping it keeps the tangent part.
    local[1] = 0.0;
    KeepoutSlide {
        pos: exit,
        vel: rotate(local, theta),
    }
}

/// `rc_intersection`: where the ray from `source` through `through` exits the circle of radius
/// `radius + 0.1` about `center`. A zero-length ray is replaced by the ray from the centre
/// through `source`.
fn ray_circle_exit(source: [f64; 2], through: [f64; 2], center: [f64; 2], radius: f64) -> [f64; 2] {
    let dir = [through[0] - source[0], through[1] - source[1]];
    let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
    if len == 0.0 {
        return ray_circle_exit(center, source, center, radius);
    }
    let unit = [dir[0] / len, dir[1] / len];
    let [x1, y1] = source;
    let [x2, y2] = through;
    let [h, k] = center;
    let r = radius + 0.1;
    let roots = if x1 == x2 {
        let s = (r * r - (x1 - h) * (x1 - h)).sqrt();
        [[x1, k + s], [x1, k - s]]
    } else if y1 == y2 {
        let s = (r * r - (y1 - k) * (y1 - k)).sqrt();
        [[h + s, y1], [h - s, y1]]
    } else {
        let m = (y2 - y1) / (x2 - x1);
        let d = y1 - m * x1;
        let a = 1.0 + m * m;
        let b = 2.0 * (-h + m * d - m * k);
        let c = -2.0 * d * k + h * h + d * d + k * k - r * r;
        let disc = (b * b - 4.0 * a * c).sqrt();
        if disc.is_nan() {
            // A nearly vertical ray (|Δx| ~ 1e-7 m, slope ~ 1e6) cancels the discriminant to a
            // negative number: the reference's `np.sqrt` returns NaN there and the player's
            // position becomes NaN (seen once in 15,000 research games). Where the reference
            // has no answer, take the exit point of the same ray from the stable parametric
            // form instead; every case the reference computes is unchanged.
            return stable_exit(source, unit, center, r);
        }
        let xa = (-b + disc) / (2.0 * a);
        let xb = (-b - disc) / (2.0 * a);
        [[xa, m * xa + d], [xb, m * xb + d]]
    };
    if roots[0] == roots[1] {
        return roots[0];
    }
    // The root lying in the ray's direction: the smaller angle between the ray and the chord.
    let p1 = [roots[0][0] - roots[1][0], roots[0][1] - roots[1][1]];
    let p2 = [-p1[0], -p1[1]];
    let angle = |p: [f64; 2]| {
        let n = (p[0] * p[0] + p[1] * p[1]).sqrt();
        ((p[0] / n) * unit[0] + (p[1] / n) * unit[1])
            .clamp(-1.0, 1.0)
            .acos()
    };
    // numpy's argmin takes the first of equal angles (NaN compares as the minimum there too).
    let (a1, a2) = (angle(p1), angle(p2));
    if a1.is_nan() || a1 <= a2 {
        roots[0]
    } else {
        roots[1]
    }
}

/// Where the ray `source + t·unit` (t > 0, `unit` of length 1) leaves the circle of radius `r`
/// about `center`, for a source inside the circle: `t = −B + √(B² − C)` with `B = unit·(s − c)`
/// and `C = |s − c|² − r² < 0`, so the root is always real.
fn stable_exit(source: [f64; 2], unit: [f64; 2], center: [f64; 2], r: f64) -> [f64; 2] {
    let rel = [source[0] - center[0], source[1] - center[1]];
    let b = unit[0] * rel[0] + unit[1] * rel[1];
    let c = rel[0] * rel[0] + rel[1] * rel[1] - r * r;
    let t = -b + (b * b - c).max(0.0).sqrt();
    [source[0] + t * unit[0], source[1] + t * unit[1]]
}

/// `reflect_vector`: reflects `v` about the tangent of the circle (centre `c`) at `p`.
fn reflect(p: [f64; 2], v: [f32; 2], c: [f64; 2]) -> [f64; 2] {
    let (vx, vy) = (v[0], v[1]);
    if vx == 0.0 && vy == 0.0 {
        return [vx as f64, vy as f64];
    }
    if p[1] == c[1] {
        return [-vx as f64, vy as f64];
    }
    if p[0] == c[0] {
        return [vx as f64, -vy as f64];
    }
    let (vx, vy) = (vx as f64, vy as f64);
    let m_tangent = -(p[0] - c[0]) / (p[1] - c[1]);
    let m_rejection = -1.0 / m_tangent;
    let b_rejection = vy - m_rejection * vx;
    let xi = b_rejection / (m_tangent - m_rejection);
    let yi = m_tangent * xi;
    let rejection = [xi - vx, yi - vy];
    [vx + 2.0 * rejection[0], vy + 2.0 * rejection[1]]
}

/// `get_rot_angle`: signed angle (radians) from the +y axis to the vector `tail → tip`.
fn rotation_from_y(tail: [f64; 2], tip: [f64; 2]) -> f64 {
    let y = [tip[0] - tail[0], tip[1] - tail[1]];
    let norm = (y[0] * y[0] + y[1] * y[1]).sqrt();
    let theta = (y[1] / norm).acos();
    // np.cross((0, 1), y) = −y_x; its sign orients the angle.
    let cross = -y[0];
    if cross > 0.0 {
        theta
    } else if cross < 0.0 {
        -theta
    } else {
        theta
    }
}

/// `rot2d`: rotates `v` counter-clockwise by `theta` radians.
fn rotate(v: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = (theta.sin(), theta.cos());
    [c * v[0] + (-s) * v[1], s * v[0] + c * v[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nearly_vertical_ray_gets_a_finite_exit_point() {
        // Recorded from a research game (fixed-policy run, seed 2): Δx = 1.2e-7 m, Δy = 0.15 m.
        // The reference's quadratic has a negative discriminant here (NaN position upstream).
        let pos = [
            f64::from_bits(4640187123107371027),
            f64::from_bits(4632331960576175024),
        ];
        let prev = [
            f64::from_bits(4640187123111484292),
            f64::from_bits(4632353071199428317),
        ];
        let center = [175.0, 50.0];
        let hit = slide(pos, prev, [0.121093124, -1.4951042], center, 5.0);
        assert!(
            hit.pos.iter().chain(&hit.vel).all(|v| v.is_finite()),
            "{hit:?}"
        );
        let r = ((hit.pos[0] - center[0]).powi(2) + (hit.pos[1] - center[1]).powi(2)).sqrt();
        assert!((r - 5.1).abs() < 1e-9, "radius {r}");
        assert!(
            hit.pos[1] > pos[1],
            "exit towards the previous position (north)"
        );
    }

    #[test]
    fn exit_point_lies_on_the_buffered_circle_towards_the_previous_position() {
        let center = [175.0, 50.0];
        // Inside the disc, having come from the west.
        let hit = slide([171.0, 50.5], [170.0, 50.2], [1.0, 0.2], center, 5.0);
        let r = ((hit.pos[0] - center[0]).powi(2) + (hit.pos[1] - center[1]).powi(2)).sqrt();
        assert!((r - 5.1).abs() < 1e-9, "radius {r}");
        assert!(hit.pos[0] < 171.0, "exit towards the previous position");
    }

    #[test]
    fn velocity_becomes_tangent() {
        let center = [175.0, 50.0];
        let hit = slide([171.0, 51.0], [170.0, 51.5], [0.4, 1.2], center, 5.0);
        let radial = [hit.pos[0] - center[0], hit.pos[1] - center[1]];
        let dot = radial[0] * hit.vel[0] + radial[1] * hit.vel[1];
        assert!(dot.abs() < 1e-9, "radial component {dot}");
        assert!(hit.vel[0].hypot(hit.vel[1]) > 0.1);
    }

    #[test]
    fn vertical_and_horizontal_rays_use_their_closed_forms() {
        let center = [0.0, 0.0];
        assert_eq!(
            ray_circle_exit([0.0, 1.0], [0.0, 2.0], center, 4.9),
            [0.0, 5.0]
        );
        assert_eq!(
            ray_circle_exit([1.0, 0.0], [-2.0, 0.0], center, 4.9),
            [-5.0, 0.0]
        );
        // A zero-length ray points from the centre through the player.
        assert_eq!(
            ray_circle_exit([0.0, -1.0], [0.0, -1.0], center, 4.9),
            [0.0, -5.0]
        );
    }
}
