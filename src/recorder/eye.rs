//! Where the camera looks from at a result: of evenly spread directions around the interaction,
//! the one from which most of the result's contact points are seen, hidden neither by the anchor
//! nor by the target, at a distance that keeps the whole interaction in view. A contact seen
//! from behind the hand (the back of the palm, the object behind it) tells a reader nothing.

use super::Eye;
use crate::geometry::order::evenly_strided;
use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;
use parry3d::math::Vector as PVec;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rayon::prelude::*;

/// Directions tried, spread evenly over the sphere.
const DIRECTIONS: usize = 64;
/// Contact points tested from each direction (an even stride over them).
const POINTS: usize = 160;
/// How far short of a contact point a line of sight may stop: contact points lie within 2 mm
/// of the object, so the object's own surface beside them must not count as hiding them.
const CLEARANCE: f64 = 0.004;

/// `n` directions spread evenly over the unit sphere (a Fibonacci lattice).
pub fn spread_directions(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// A mesh as parry's triangle mesh (f32), for lines of sight; `None` for one parry refuses.
fn occluder(mesh: &Mesh) -> Option<TriMesh> {
    let v = mesh.vertices.iter().map(|p| PVec::new(p.x as f32, p.y as f32, p.z as f32)).collect();
    TriMesh::new(v, mesh.triangles.clone()).ok()
}

/// How many of `points` are seen from `eye`: the segment from the eye to the point, stopped
/// `clearance` short of it, crosses none of `occluders`.
pub fn visible(occluders: &[TriMesh], points: &[Point3<f64>], eye: &Point3<f64>, clearance: f64) -> usize {
    let origin = PVec::new(eye.x as f32, eye.y as f32, eye.z as f32);
    points
        .iter()
        .filter(|p| {
            let to = *p - eye;
            let length = to.norm();
            if length <= clearance {
                return true;
            }
            let d = to / length;
            let ray = Ray::new(origin, PVec::new(d.x as f32, d.y as f32, d.z as f32));
            let reach = (length - clearance) as f32;
            occluders.iter().all(|m| m.cast_local_ray(&ray, reach, true).is_none())
        })
        .count()
}

/// The eye from which most of `contact` (the result's contact points) is seen past `anchor` and
/// `object`, looking at the interaction's centre with world +z up (+y when it is the line of
/// sight); `None` when no contact point is seen from anywhere (or there is none).
pub fn contact_eye(anchor: &Mesh, object: &Mesh, contact: &[Point3<f64>]) -> Option<Eye> {
    let (lo, hi) = crate::geometry::bounding_box(anchor.vertices.iter().chain(&object.vertices))?;
    let center = Point3::from((lo.coords + hi.coords) * 0.5);
    let radius = ((hi - lo).norm() * 0.5).max(1e-3);
    let occluders: Vec<TriMesh> = [anchor, object].into_iter().filter_map(occluder).collect();
    let points = evenly_strided(contact, POINTS);
    let directions = spread_directions(DIRECTIONS);
    let counts: Vec<usize> = directions
        .par_iter()
        .map(|d| visible(&occluders, &points, &(center + d * (2.2 * radius)), CLEARANCE))
        .collect();
    // The most points seen; ties to the first direction, so the choice is the same every run.
    let (best, &count) = counts.iter().enumerate().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))?;
    if count == 0 {
        return None;
    }
    let dir = directions[best];
    let up = [Vector3::z(), Vector3::y()]
        .into_iter()
        .find_map(|u| (u - dir * u.dot(&dir)).try_normalize(1e-3))
        .unwrap_or_else(Vector3::y);
    let f = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    Some(Eye { position: f((center + dir * (2.2 * radius)).coords), target: f(center.coords), up: f(up) })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square plate of side 2 at height z, two triangles.
    fn plate(z: f64) -> Mesh {
        let v = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| Point3::new(x, y, z)).to_vec();
        Mesh::new(v, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn directions_are_unit_and_spread_over_the_whole_sphere() {
        let d = spread_directions(64);
        assert!(d.iter().all(|v| (v.norm() - 1.0).abs() < 1e-12));
        // Their mean is near the centre, and every octant holds some.
        assert!(d.iter().sum::<Vector3<f64>>().norm() / 64.0 < 0.05);
        for o in 0..8 {
            let s = |b: usize, x: f64| if o >> b & 1 == 1 { x > 0.0 } else { x < 0.0 };
            assert!(d.iter().any(|v| s(0, v.x) && s(1, v.y) && s(2, v.z)), "octant {o}");
        }
    }

    #[test]
    fn a_plate_hides_the_points_under_it_from_above_only() {
        let points: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(-0.5 + 0.1 * i as f64, 0.2, -0.05)).collect();
        let plate = [occluder(&plate(0.0)).unwrap()];
        assert_eq!(visible(&plate, &points, &Point3::new(0.0, 0.0, 3.0), CLEARANCE), 0);
        assert_eq!(visible(&plate, &points, &Point3::new(0.0, 0.0, -3.0), CLEARANCE), 10);
        // Brute force: from an eye to the side, a point (some under the plate, some beyond its
        // edge) is hidden when the segment to it crosses z = 0 within the plate.
        let points: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(-0.5 + 0.2 * i as f64, 0.2, -0.05)).collect();
        let eye = Point3::new(2.5, 0.3, 0.4);
        let hidden = points
            .iter()
            .filter(|p| {
                let t = eye.z / (eye.z - p.z);
                let x = eye + (*p - eye) * t;
                x.x.abs() < 1.0 && x.y.abs() < 1.0
            })
            .count();
        assert_eq!(visible(&plate, &points, &eye, CLEARANCE), points.len() - hidden);
        assert!(hidden > 0 && hidden < points.len(), "a case with both kinds: {hidden}");
    }

    #[test]
    fn the_eye_sees_the_contact_from_the_open_side() {
        // The contact points lie under a plate (the "hand") on top of a slab (the "object"):
        // seen from the side only, between the two.
        let hand = plate(0.0);
        let object = plate(-0.1);
        let contact: Vec<Point3<f64>> = (0..20).map(|i| Point3::new(0.95, -0.9 + 0.09 * i as f64, -0.05)).collect();
        let eye = contact_eye(&hand, &object, &contact).expect("the contact is seen from somewhere");
        let seen = visible(
            &[occluder(&hand).unwrap(), occluder(&object).unwrap()],
            &contact,
            &Point3::new(eye.position[0] as f64, eye.position[1] as f64, eye.position[2] as f64),
            CLEARANCE,
        );
        assert!(seen >= 10, "{seen} of 20 seen from {:?}", eye.position);
        assert!(eye.position[0] > 0.0, "the eye is on the open side (+x): {:?}", eye.position);
        // Nothing to see: no eye.
        assert!(contact_eye(&hand, &object, &[]).is_none());
    }
}
