//! Angle and vector conversions with the reference's exact arithmetic (spec §2.1).
//!
//! Headings are nautical degrees: 0 = +y (north), 90 = +x (east), clockwise positive.
//! The reference mixes `float64` and `float32`; each function here states which it uses,
//! because the rounding of those round-trips is part of the behaviour being reproduced.

use std::f64::consts::PI;

/// `math.radians` factor, computed exactly as CPython does (`π / 180`).
pub const DEG_TO_RAD: f64 = PI / 180.0;
/// `math.degrees` factor, computed exactly as CPython does (`180 / π`).
pub const RAD_TO_DEG: f64 = 180.0 / PI;

/// Python's float `%`: the result takes the sign of the divisor.
#[inline]
pub fn py_mod(x: f64, m: f64) -> f64 {
    // `fmod` is exact; for |x| < 2m it is x, x − m or x + m, which are exact too, so this
    // shortcut (for the angles the simulator feeds it) returns the same bits, faster.
    let r = if m > 0.0 && x.abs() < m {
        x
    } else if m > 0.0 && x >= m && x < 2.0 * m {
        x - m
    } else if m > 0.0 && x <= -m && x > -2.0 * m {
        x + m
    } else {
        x % m
    };
    if r != 0.0 {
        if (r < 0.0) != (m < 0.0) {
            r + m
        } else {
            r
        }
    } else {
        0.0_f64.copysign(m)
    }
}

/// Wraps an angle into [−180, 180] by adding or subtracting 360 (both ends are kept as they are).
///
/// The reference loops, one 360 at a time; so does this for every angle a game produces (a few
/// turns at most, the same bits). Beyond ±36,000° (only reachable through absurd settings, on
/// which the reference never returns) the angle is first reduced exactly with `%`, and an
/// infinite one gives NaN instead of a loop without end.
#[inline]
pub fn angle180(mut deg: f64) -> f64 {
    if deg.abs() > 36_000.0 {
        deg %= 360.0;
    }
    while deg > 180.0 {
        deg -= 360.0;
    }
    while deg < -180.0 {
        deg += 360.0;
    }
    deg
}

/// `atan2(y, x)`, with the axis-aligned cases (a zero component, as for the closest point of
/// a wall or of the scrimmage line) answered inline: C99 Annex F fixes those results (±0,
/// ±π/2, ±π), so the bits are libm's, without the call.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    if x == 0.0 && y.is_finite() && y != 0.0 {
        FRAC_PI_2.copysign(y)
    } else if y == 0.0 && x.is_finite() && x != 0.0 {
        if x.is_sign_positive() {
            y
        } else {
            PI.copysign(y)
        }
    } else {
        y.atan2(x)
    }
}

/// Heading of a vector from its components, `angle180((90 − atan2d(y, x)) mod 360)`.
#[inline]
pub fn heading_of(x: f64, y: f64) -> f64 {
    let angle = atan2(y, x) * RAD_TO_DEG;
    angle180(py_mod(90.0 - angle, 360.0))
}

/// `vec_to_mag_heading` for a `float64` vector: magnitude and heading.
#[inline]
pub fn mag_heading_f64(x: f64, y: f64) -> (f64, f64) {
    ((x * x + y * y).sqrt(), heading_of(x, y))
}

/// `vec_to_mag_heading` for a `float32` vector: the magnitude is computed in `float32`
/// (numpy's `norm` of a `float32` array), the heading in `float64`.
#[inline]
pub fn mag_heading_f32(x: f32, y: f32) -> (f32, f64) {
    ((x * x + y * y).sqrt(), heading_of(x as f64, y as f64))
}

/// `mag_heading_to_vec`: the vector of a magnitude along a heading, rounded to `float32`.
#[inline]
pub fn heading_to_vec(mag: f64, heading: f64) -> [f32; 2] {
    let angle = py_mod(90.0 - heading, 360.0) * DEG_TO_RAD;
    [(mag * angle.cos()) as f32, (mag * angle.sin()) as f32]
}

/// Bearing of a heading relative to another heading, `angle180((h − rel) mod 360)`.
#[inline]
pub fn relative_bearing(heading: f64, relative_to: f64) -> f64 {
    angle180(py_mod(heading - relative_to, 360.0))
}

/// Distance and bearing from `a` to `b` in `float64`, relative to `heading`.
#[inline]
pub fn range_bearing_f64(a: [f64; 2], b: [f64; 2], heading: f64) -> (f64, f64) {
    let (mag, hdg) = mag_heading_f64(b[0] - a[0], b[1] - a[1]);
    (mag, relative_bearing(hdg, heading))
}

/// Distance and bearing from `a` to `b` computed on `float32` points (a `float32` difference
/// and norm), relative to `heading`.
#[inline]
pub fn range_bearing_f32(a: [f32; 2], b: [f32; 2], heading: f64) -> (f32, f64) {
    let (mag, hdg) = mag_heading_f32(b[0] - a[0], b[1] - a[1]);
    (mag, relative_bearing(hdg, heading))
}

/// Euclidean distance in `float64` (numpy `norm` of the difference).
#[inline]
pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

/// A `float32` segment, as the reference stores its walls and scrimmage line, with the
/// length and direction that `closest_point_on_line` recomputes each call precomputed (the
/// same `float32` operations, so the same bits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First endpoint.
    pub a: [f32; 2],
    /// Second endpoint.
    pub b: [f32; 2],
    ab: [f32; 2],
    len: f32,
    unit: [f32; 2],
}

impl Segment {
    /// The segment from `a` to `b`.
    pub fn new(a: [f32; 2], b: [f32; 2]) -> Self {
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len = (ab[0] * ab[0] + ab[1] * ab[1]).sqrt();
        Self {
            a,
            b,
            ab,
            len,
            unit: [ab[0] / len, ab[1] / len],
        }
    }

    /// The point of the segment closest to `p`, in `float32` as the reference computes it.
    #[inline]
    pub fn closest_point(&self, p: [f32; 2]) -> [f32; 2] {
        let ap = [p[0] - self.a[0], p[1] - self.a[1]];
        let proj = (ap[0] * self.ab[0] + ap[1] * self.ab[1]) / self.len;
        if proj <= 0.0 {
            self.a
        } else if proj >= self.len {
            self.b
        } else {
            [
                self.a[0] + self.unit[0] * proj,
                self.a[1] + self.unit[1] * proj,
            ]
        }
    }
}

/// The point of segment `a`–`b` closest to `p` in `float64` (the hard defender's guard point).
/// Degenerate segments give NaN coordinates, as in the reference.
#[inline]
pub fn closest_point_on_segment_f64(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len = (ab[0] * ab[0] + ab[1] * ab[1]).sqrt();
    let unit = [ab[0] / len, ab[1] / len];
    let proj = (ap[0] * ab[0] + ap[1] * ab[1]) / len;
    if proj <= 0.0 {
        a
    } else if proj >= len {
        b
    } else {
        [a[0] + unit[0] * proj, a[1] + unit[1] * proj]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn py_mod_follows_python() {
        assert_eq!(py_mod(-90.0, 360.0), 270.0);
        assert_eq!(py_mod(450.0, 360.0), 90.0);
        assert_eq!(py_mod(-360.0, 360.0), 0.0);
        assert!(py_mod(-0.0, 360.0).is_sign_positive());
        assert_eq!(py_mod(-720.0, 360.0), 0.0);
        assert_eq!(py_mod(719.5, 360.0), 359.5);
    }

    #[test]
    fn py_mod_shortcut_equals_fmod() {
        let mut x = -1000.0f64;
        while x < 1000.0 {
            let reference = {
                let r = x % 360.0;
                if r != 0.0 && r < 0.0 {
                    r + 360.0
                } else if r == 0.0 {
                    0.0
                } else {
                    r
                }
            };
            assert_eq!(py_mod(x, 360.0).to_bits(), reference.to_bits(), "{x}");
            x += 0.123_456_789_012_345;
        }
    }

    #[test]
    fn axis_aligned_atan2_equals_libm() {
        for (y, x) in [
            (1.5, 0.0),
            (-2.0, 0.0),
            (3.0, -0.0),
            (-3.0, -0.0),
            (0.0, 2.0),
            (-0.0, 2.0),
            (0.0, -2.0),
            (-0.0, -2.0),
            (0.0, 0.0),
            (1.0, 1.0),
        ] {
            assert_eq!(
                atan2(y, x).to_bits(),
                y.atan2(x).to_bits(),
                "atan2({y}, {x})"
            );
        }
    }

    #[test]
    fn angle180_keeps_both_ends() {
        assert_eq!(angle180(180.0), 180.0);
        assert_eq!(angle180(-180.0), -180.0);
        assert_eq!(angle180(190.0), -170.0);
        assert_eq!(angle180(-540.0), -180.0);
        // Absurd angles return at once (the reference would loop for ever).
        for deg in [1e308, -1e300, 3.6e4 + 1.0, 1e17] {
            let a = angle180(deg);
            assert!((-180.0..=180.0).contains(&a), "{deg}: {a}");
        }
        assert!(angle180(f64::INFINITY).is_nan());
    }

    #[test]
    fn headings_are_nautical() {
        assert_eq!(heading_of(0.0, 1.0), 0.0);
        assert_eq!(heading_of(1.0, 0.0), 90.0);
        assert_eq!(heading_of(0.0, -1.0), 180.0);
        assert_eq!(heading_of(-1.0, 0.0), -90.0);
        let v = heading_to_vec(2.0, 90.0);
        assert!((v[0] - 2.0).abs() < 1e-6 && v[1].abs() < 1e-6);
    }

    #[test]
    fn bearing_is_relative_and_clockwise() {
        // b is due east of a; facing north it is 90° to the right, facing east dead ahead.
        let (d, b) = range_bearing_f64([0.0, 0.0], [3.0, 0.0], 0.0);
        assert_eq!((d, b), (3.0, 90.0));
        assert_eq!(range_bearing_f64([0.0, 0.0], [3.0, 0.0], 90.0).1, 0.0);
        assert_eq!(range_bearing_f64([0.0, 0.0], [3.0, 0.0], 135.0).1, -45.0);
    }

    #[test]
    fn closest_point_clamps_to_the_segment() {
        let (a, b) = ([0.0f32, 0.0], [10.0f32, 0.0]);
        let s = Segment::new(a, b);
        assert_eq!(s.closest_point([3.0, 5.0]), [3.0, 0.0]);
        assert_eq!(s.closest_point([-3.0, 5.0]), a);
        assert_eq!(s.closest_point([13.0, 5.0]), b);
        let (a, b) = ([0.0f64, 0.0], [10.0f64, 0.0]);
        assert_eq!(closest_point_on_segment_f64(a, b, [3.0, 5.0]), [3.0, 0.0]);
        assert_eq!(closest_point_on_segment_f64(a, b, [13.0, 5.0]), b);
    }
}
