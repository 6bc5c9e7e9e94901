//! `dina grasp`'s grasp types on real objects (YCB scans) and both our hands: the thumb and the
//! type's fingers touch, no digit goes through another or the palm (checked here independently
//! of the grasp code's own capsules), a wrap touches with at least 60 vertices (built-in hand),
//! and the squeeze presses the contact in without going deeper than asked.

mod common;

use dina::analogy::surface_centroid;
use dina::distance::SurfaceDistance;
use dina::geometry::segment_segment::segment_segment;
use dina::geometry::Vector3;
use dina::grasp::{grasp, Finger, Grasp, GraspSettings, GraspType};
use dina::hand::{kinematics, HandModel};
use rayon::prelude::*;

fn hands(data: &std::path::Path) -> Vec<(&'static str, HandModel)> {
    let cc0 = dina::hand::file::load_skinned_hand(&data.join("hands/makehuman_right_hand.json")).expect("CC0 hand");
    vec![("builtin", dina::hand::builtin::builtin_hand()), ("cc0", cc0.model)]
}

fn object(data: &std::path::Path, name: &str) -> SurfaceDistance {
    let mesh = dina::mesh::load::load_mesh(
        &data.join(format!("objects/ycb/{name}.obj")),
        dina::mesh::load::DEFAULT_WELD_TOLERANCE,
    )
    .expect(name)
    .mesh;
    SurfaceDistance::new(&mesh).with_clearance_grid(64)
}

fn run(model: &HandModel, object: &SurfaceDistance, settings: &GraspSettings) -> Grasp {
    let centroid = surface_centroid(object.mesh());
    grasp(model, object, &centroid, &Vector3::x(), None, settings).expect("the hand reaches the object")
}

/// Every digit's bones (posed) stay at least half the digit's thickness away from every other
/// digit's skin and, for the bones beyond the root, from the palm's: a digit through another
/// would put its bone inside the other's skin.
fn passes_through(model: &HandModel, articulation: &[f64]) -> Option<String> {
    let rest = kinematics::frames(model, &model.rest_articulation());
    let posed = kinematics::frames(model, articulation);
    let skin = kinematics::skin(model, &posed);
    let digit_of = |j: usize| Finger::ALL.into_iter().find(|f| f.joints().contains(&j));
    let bone = |f: &kinematics::Frames, j: usize| (f.apply(j, &model.joints[j]), f.apply(j, &model.tails[j]));
    for a in Finger::ALL {
        // The digit's thickness: the 10th percentile of its vertices' distances to its bones.
        let mut d: Vec<f64> = (0..skin.len())
            .filter(|&v| digit_of(model.skin.dominant(v)) == Some(a))
            .map(|v| {
                let x = kinematics::skin_vertex(model, &rest, v);
                a.joints()
                    .iter()
                    .map(|&j| {
                        let (p, q) = bone(&rest, j);
                        segment_segment(&x, &x, &p, &q).0
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        d.sort_by(f64::total_cmp);
        let thickness = d[d.len() / 10];
        for (k, &j) in a.joints().iter().enumerate() {
            let (p, q) = bone(&posed, j);
            for (v, x) in skin.iter().enumerate() {
                let owner = model.skin.dominant(v);
                let other = match digit_of(owner) {
                    Some(b) => b != a,
                    None => k > 0, // the palm, for the bones beyond the root
                };
                if other && segment_segment(x, x, &p, &q).0 < 0.5 * thickness {
                    return Some(format!(
                        "bone {} of the {} is {:.1} mm from vertex {v} (joint {owner}), thinner than half its thickness {:.1} mm",
                        k + 1,
                        a.name(),
                        segment_segment(x, x, &p, &q).0 * 1e3,
                        thickness * 1e3
                    ));
                }
            }
        }
    }
    None
}

#[test]
fn grasp_types_touch_with_the_thumb_and_their_fingers_without_self_collision() {
    let Some(data) = common::shared_data() else { return };
    let cases: [(GraspType, [&str; 5]); 4] = [
        (
            GraspType::Wrap,
            [
                "005_tomato_soup_can",
                "006_mustard_bottle",
                "021_bleach_cleanser",
                "002_master_chef_can",
                "010_potted_meat_can",
            ],
        ),
        (GraspType::Pinch, ["011_banana", "040_large_marker", "061_foam_brick", "009_gelatin_box", "037_scissors"]),
        (
            GraspType::Tripod,
            ["011_banana", "040_large_marker", "061_foam_brick", "009_gelatin_box", "007_tuna_fish_can"],
        ),
        (GraspType::Lateral, ["025_mug", "009_gelatin_box", "037_scissors", "024_bowl", "051_large_clamp"]),
    ];
    let hands = hands(&data);
    let jobs: Vec<(usize, GraspType, &str)> = (0..hands.len())
        .flat_map(|h| cases.iter().flat_map(move |(t, objs)| objs.iter().map(move |o| (h, *t, *o))))
        .collect();
    let failures: Vec<String> = jobs
        .par_iter()
        .filter_map(|&(h, grasp_type, name)| {
            let (hand, model) = &hands[h];
            let settings = GraspSettings { grasp: grasp_type, ..GraspSettings::default() };
            let settings = if grasp_type == GraspType::Wrap {
                GraspSettings { palm_clearance: 0.001, ..settings } // dina grasp's default for wrap
            } else {
                settings
            };
            let g = run(model, &object(&data, name), &settings);
            let label = format!("{hand} {} on {name}", grasp_type.name());
            eprintln!("{label}: {:?}, {} vertices within 2 mm", g.touching, g.contact_vertices);
            let missing: Vec<&str> =
                grasp_type.required().iter().filter(|f| !g.touching.contains(f)).map(|f| f.name()).collect();
            if !missing.is_empty() {
                return Some(format!("{label}: the {} do not touch", missing.join(", ")));
            }
            if !g.self_collisions.is_empty() {
                return Some(format!("{label}: capsules collide: {:?}", g.self_collisions));
            }
            if let Some(why) = passes_through(model, &g.articulation) {
                return Some(format!("{label}: {why}"));
            }
            if g.max_depth > 2e-4 {
                return Some(format!("{label}: {:.2} mm inside the object", g.max_depth * 1e3));
            }
            if grasp_type == GraspType::Wrap && *hand == "builtin" && g.contact_vertices < 60 {
                return Some(format!("{label}: only {} vertices within 2 mm (want 60)", g.contact_vertices));
            }
            None
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn hook_touches_with_the_fingers_and_squeeze_presses_in_as_far_as_asked() {
    let Some(data) = common::shared_data() else { return };
    let model = dina::hand::builtin::builtin_hand();
    let can = object(&data, "005_tomato_soup_can");
    let hook = run(&model, &can, &GraspSettings { grasp: GraspType::Hook, ..GraspSettings::default() });
    assert!(hook.touching.contains(&Finger::Index) && hook.touching.contains(&Finger::Middle), "{:?}", hook.touching);
    let plain = run(&model, &can, &GraspSettings { palm_clearance: 0.001, ..GraspSettings::default() });
    let squeezed =
        run(&model, &can, &GraspSettings { palm_clearance: 0.001, squeeze: 0.002, ..GraspSettings::default() });
    assert!(plain.max_depth <= 2e-4, "{}", plain.max_depth);
    assert!(
        squeezed.max_depth > 0.001 && squeezed.max_depth <= 0.0022,
        "a 2 mm squeeze goes {:.2} mm in",
        squeezed.max_depth * 1e3
    );
    assert!(
        squeezed.contact_vertices > plain.contact_vertices,
        "{} vs {}",
        squeezed.contact_vertices,
        plain.contact_vertices
    );
    // The bone check itself: the index and the middle finger, straight in the palm's plane,
    // abducted into each other, go through each other.
    let mut crossed = model.rest_articulation();
    let (ia, ma) = (model.dof_index("index1_abduct").unwrap(), model.dof_index("middle1_abduct").unwrap());
    crossed[ia] = model.dofs[ia].lower;
    crossed[ma] = model.dofs[ma].upper;
    crossed[model.dof_index("index2_flex").unwrap()] = 0.3;
    assert!(passes_through(&model, &crossed).is_some(), "the bone check misses a finger through another");
    assert!(passes_through(&model, &model.rest_articulation()).is_none());
}

/// The realistic demo set: at least 12 demos over at least 8 YCB objects and 4 grasp types, on
/// both hands, the thumb touching in all but the hook, measured from the demo files themselves.
#[test]
fn the_realistic_demo_set_holds_real_grasps() {
    let Some(_) = common::shared_data() else { return };
    let dir = common::root().join("tests/demos/realistic");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let (mut objects, mut types, mut hands) =
        (std::collections::BTreeSet::new(), std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
    for path in &files {
        let demo = dina::demo::Demo::load(path).unwrap();
        let text = std::fs::read_to_string(path).unwrap();
        let kind = ["wrap", "pinch", "tripod", "lateral", "hook"]
            .into_iter()
            .find(|t| text.starts_with(&format!("# A {t} grasp")))
            .unwrap_or_else(|| panic!("{}: no grasp type in its comment", path.display()));
        let loaded = dina::pipeline::load_demo(&demo, dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap();
        let (hand, object) = (loaded.anchor.hand.unwrap(), loaded.source);
        let surface = SurfaceDistance::new(&object);
        let check = dina::hand::collision::SelfCollision::new(&hand.model);
        let g = dina::grasp::measure(&hand.model, &hand.placement, &surface, hand.articulation.clone(), &check);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if kind != "hook" {
            assert!(g.touching.contains(&Finger::Thumb), "{name}: the thumb does not touch ({:?})", g.touching);
        }
        assert!(g.touching.len() >= 2, "{name}: {:?}", g.touching);
        assert!(g.self_collisions.is_empty(), "{name}: {:?}", g.self_collisions);
        assert!(passes_through(&hand.model, &hand.articulation).is_none(), "{name}");
        objects.insert(demo.source.mesh.name());
        types.insert(kind);
        hands.insert(hand.model.name.clone());
    }
    assert!(
        files.len() >= 12 && objects.len() >= 8 && types.len() >= 4 && hands.len() >= 2,
        "{files:?} {objects:?} {types:?} {hands:?}"
    );
}
