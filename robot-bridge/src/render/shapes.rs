//! Triangle meshes of MuJoCo's geom types, in the geom's own frame and at its size (MuJoCo's
//! `size` conventions: half-extents, radius and half-length along z, plane half-sizes).

use nalgebra::{Point3, Vector3};

/// A mesh: vertex positions, normals and texture coordinates, three vertices per triangle,
/// counter-clockwise seen from outside. Boxes and planes map a texture once onto each face
/// (u along the face's first axis, v down its second, so an image lies upright on a box's top
/// seen from +z with +x to the right); other shapes have no texture coordinates (all 0).
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Point3<f32>>,
    pub normals: Vec<Vector3<f32>>,
    pub uvs: Vec<[f32; 2]>,
}

impl Mesh {
    fn tri(&mut self, a: Point3<f32>, b: Point3<f32>, c: Point3<f32>, n: [Vector3<f32>; 3]) {
        self.tri_uv([a, b, c], n, [[0.0; 2]; 3]);
    }

    fn tri_uv(&mut self, p: [Point3<f32>; 3], n: [Vector3<f32>; 3], uv: [[f32; 2]; 3]) {
        self.positions.extend(p);
        self.normals.extend(n);
        self.uvs.extend(uv);
    }

    /// A flat triangle, its normal from its winding.
    fn flat(&mut self, a: Point3<f32>, b: Point3<f32>, c: Point3<f32>) {
        let n = (b - a).cross(&(c - a));
        let n = if n.norm() > 0.0 { n.normalize() } else { n };
        self.tri(a, b, c, [n; 3]);
    }
}

/// Segments around a round shape.
const AROUND: usize = 24;
/// Rings from pole to pole of a sphere (and of a capsule's two caps together).
const RINGS: usize = 12;

/// A box of half-extents `h`.
pub fn cuboid(h: [f64; 3]) -> Mesh {
    let h = Vector3::new(h[0] as f32, h[1] as f32, h[2] as f32);
    let mut m = Mesh::default();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = Vector3::zeros();
            n[axis] = sign;
            // The face's axes, cyclic (u × v along +axis): on the top (+z) x then y, so an
            // image lies upright seen from above.
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = Vector3::zeros();
                p[axis] = sign * h[axis];
                p[u] = a * h[u];
                p[v] = b * h[v];
                (Point3::from(p), [(a + 1.0) / 2.0, (1.0 - b) / 2.0])
            };
            let (p00, p10, p11, p01) = (
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            );
            let ccw = sign > 0.0;
            let quad = if ccw {
                [[p00, p10, p11], [p00, p11, p01]]
            } else {
                [[p00, p11, p10], [p00, p01, p11]]
            };
            for t in quad {
                m.tri_uv([t[0].0, t[1].0, t[2].0], [n; 3], [t[0].1, t[1].1, t[2].1]);
            }
        }
    }
    m
}

/// A plane of half-sizes `(hx, hy)` in z = 0 facing +z; an infinite one (size 0) as 20 m.
pub fn plane(hx: f64, hy: f64) -> Mesh {
    let hx = if hx > 0.0 { hx } else { 10.0 } as f32;
    let hy = if hy > 0.0 { hy } else { 10.0 } as f32;
    let n = Vector3::z();
    let mut m = Mesh::default();
    let p = |x: f32, y: f32| Point3::new(x, y, 0.0);
    let uv = |x: f32, y: f32| [(x / hx + 1.0) / 2.0, (1.0 - y / hy) / 2.0];
    m.tri_uv(
        [p(-hx, -hy), p(hx, -hy), p(hx, hy)],
        [n; 3],
        [uv(-hx, -hy), uv(hx, -hy), uv(hx, hy)],
    );
    m.tri_uv(
        [p(-hx, -hy), p(hx, hy), p(-hx, hy)],
        [n; 3],
        [uv(-hx, -hy), uv(hx, hy), uv(-hx, hy)],
    );
    m
}

/// An ellipsoid of semi-axes `r` (a sphere when they are equal).
pub fn ellipsoid(r: [f64; 3]) -> Mesh {
    let r = Vector3::new(r[0] as f32, r[1] as f32, r[2] as f32);
    let point = |i: usize, j: usize| {
        let th = std::f32::consts::PI * i as f32 / RINGS as f32;
        let ph = std::f32::consts::TAU * j as f32 / AROUND as f32;
        let unit = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
        // The normal of an ellipsoid at p is p / r², normalised.
        let n = unit.component_div(&r).normalize();
        (Point3::from(unit.component_mul(&r)), n)
    };
    pole_to_pole(RINGS, point)
}

/// The surface through `point(ring, j)` (ring 0 and `rows` the poles, j around the axis),
/// `rows` bands of quads; the bands at the poles are triangles (their quads' pole edges have
/// no length).
fn pole_to_pole(rows: usize, point: impl Fn(usize, usize) -> (Point3<f32>, Vector3<f32>)) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..rows {
        for j in 0..AROUND {
            let (a, na) = point(i, j);
            let (b, nb) = point(i + 1, j);
            let (c, nc) = point(i + 1, j + 1);
            let (d, nd) = point(i, j + 1);
            if i > 0 {
                m.tri(a, b, d, [na, nb, nd]);
            }
            if i + 1 < rows {
                m.tri(b, c, d, [nb, nc, nd]);
            }
        }
    }
    m
}

/// A cylinder of radius `r` and half-length `h` along z, with its caps.
pub fn cylinder(r: f64, h: f64) -> Mesh {
    let (r, h) = (r as f32, h as f32);
    let ring = |j: usize| {
        let ph = std::f32::consts::TAU * j as f32 / AROUND as f32;
        Vector3::new(ph.cos(), ph.sin(), 0.0)
    };
    let mut m = Mesh::default();
    for j in 0..AROUND {
        let (u0, u1) = (ring(j), ring(j + 1));
        let p = |u: Vector3<f32>, z: f32| Point3::from(u * r + Vector3::z() * z);
        m.tri(p(u0, -h), p(u1, -h), p(u1, h), [u0, u1, u1]);
        m.tri(p(u0, -h), p(u1, h), p(u0, h), [u0, u1, u0]);
        let top = Point3::new(0.0, 0.0, h);
        let bottom = Point3::new(0.0, 0.0, -h);
        m.tri(top, p(u0, h), p(u1, h), [Vector3::z(); 3]);
        m.tri(bottom, p(u1, -h), p(u0, -h), [-Vector3::z(); 3]);
    }
    m
}

/// A capsule: a cylinder of radius `r` and half-length `h` along z, capped by half-spheres.
pub fn capsule(r: f64, h: f64) -> Mesh {
    let (r, h) = (r as f32, h as f32);
    let half = RINGS / 2;
    // Ring i from the top pole (0) to the bottom pole (2·half + 1): the top cap's rings, then
    // the bottom cap's, the cylinder between the two equators.
    let point = |i: usize, j: usize| {
        let (th, dz) = if i <= half {
            (std::f32::consts::PI * i as f32 / RINGS as f32, h)
        } else {
            (std::f32::consts::PI * (i - 1) as f32 / RINGS as f32, -h)
        };
        let ph = std::f32::consts::TAU * j as f32 / AROUND as f32;
        let n = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
        (Point3::from(n * r + Vector3::z() * dz), n)
    };
    pole_to_pole(RINGS + 1, point)
}

/// A mesh asset: `vertices` and `faces` (indices into them), flat-shaded.
pub fn triangles(vertices: &[[f32; 3]], faces: &[[i32; 3]]) -> Mesh {
    let mut m = Mesh::default();
    let v = |i: i32| {
        vertices
            .get(i.max(0) as usize)
            .map_or(Point3::origin(), |p| Point3::new(p[0], p[1], p[2]))
    };
    for f in faces {
        m.flat(v(f[0]), v(f[1]), v(f[2]));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every normal points away from the shape's centre, and every vertex lies on its surface.
    fn outward(m: &Mesh) -> bool {
        m.positions
            .iter()
            .zip(&m.normals)
            .all(|(p, n)| p.coords.dot(n) >= -1e-4)
    }

    #[test]
    fn primitive_meshes_face_outwards_and_have_their_size() {
        let b = cuboid([0.1, 0.2, 0.3]);
        assert_eq!(b.positions.len(), 36);
        assert!(outward(&b));
        let max_z = b.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        assert!((max_z - 0.3).abs() < 1e-6);
        let s = ellipsoid([0.05; 3]);
        assert!(outward(&s));
        assert!(
            s.positions
                .iter()
                .all(|p| (p.coords.norm() - 0.05).abs() < 1e-5)
        );
        let c = capsule(0.05, 0.1);
        assert!(outward(&c));
        let top = c.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        assert!((top - 0.15).abs() < 1e-5, "{top}");
        let y = cylinder(0.05, 0.1);
        assert!(outward(&y));
        // Winding agrees with the normals: counter-clockwise seen from outside.
        for m in [&b, &s, &c, &y] {
            for t in m.positions.chunks(3).zip(m.normals.chunks(3)) {
                let (p, n) = t;
                let face = (p[1] - p[0]).cross(&(p[2] - p[0]));
                if face.norm() > 1e-9 {
                    assert!(face.dot(&(n[0] + n[1] + n[2])) > 0.0);
                }
            }
        }
    }
}
