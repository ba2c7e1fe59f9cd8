//! Meshes: real files from `../shared/data` (set `MIPFIT_DATA` to move it; tests print `SKIP`
//! and pass when it is absent), built-ins, tangent orientation, seams, bounding spheres, and the
//! bad-input corpus in `tests/bad_meshes/` (and `huge-vertex-count.ply` of `mipfit-io`'s
//! `tests/bad/`), and the memory budget of loading.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mipfit_io::{ErrorKind, IoError};
use mipfit_mesh::{
    builtin_mesh, generate_uvs, load_mesh, load_mesh_report, load_mesh_report_with, LoadOptions,
    LoadReport, Mesh, MeshLimits, UvProjection, BUILTIN_MESHES,
};

// ---------------------------------------------------------------- helpers

/// `MIPFIT_DATA`, else `../shared/data` beside the repository.
fn data_root() -> PathBuf {
    match std::env::var_os("MIPFIT_DATA") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// A file of the shared test data, or `None` after printing a `SKIP` line.
fn data_file(test: &str, relative: &str) -> Option<PathBuf> {
    let path = data_root().join(relative);
    if path.is_file() {
        Some(path)
    } else {
        println!(
            "SKIP {test}: test data {} not found (set MIPFIT_DATA)",
            path.display()
        );
        None
    }
}

fn here(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(relative)
}

type V3 = [f32; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn scale(a: V3, s: f32) -> V3 {
    a.map(|c| c * s)
}
fn len(a: V3) -> f32 {
    dot(a, a).sqrt()
}

/// Asserts the invariants of a finished mesh, independently of `Mesh::check_invariants`.
fn assert_valid(mesh: &Mesh) {
    let n = mesh.positions.len();
    assert!(n > 0 && !mesh.triangles.is_empty(), "{}: empty", mesh.name);
    assert_eq!(mesh.normals.len(), n, "{}", mesh.name);
    assert_eq!(mesh.uvs.len(), n, "{}", mesh.name);
    assert_eq!(mesh.tangents.len(), n, "{}", mesh.name);
    for i in 0..n {
        let (p, nr, uv, t) = (
            mesh.positions[i],
            mesh.normals[i],
            mesh.uvs[i],
            mesh.tangents[i],
        );
        assert!(
            p.iter()
                .chain(&nr)
                .chain(&uv)
                .chain(&t)
                .all(|c| c.is_finite()),
            "{i}"
        );
        assert!(
            (len(nr) - 1.0).abs() < 1e-3,
            "{}: normal {i} {nr:?}",
            mesh.name
        );
        assert!(
            (len([t[0], t[1], t[2]]) - 1.0).abs() < 1e-3,
            "{}: tangent {i}",
            mesh.name
        );
        assert!(
            t[3] == 1.0 || t[3] == -1.0,
            "{}: w {i} = {}",
            mesh.name,
            t[3]
        );
    }
    for t in &mesh.triangles {
        assert!(t.iter().all(|&i| (i as usize) < n), "{}: {t:?}", mesh.name);
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "{}: {t:?}",
            mesh.name
        );
    }
    assert_eq!(mesh.check_invariants(), Ok(()));
}

/// `∂P/∂u` and `∂P/∂v` of one triangle, `None` when its UV area is (nearly) zero.
fn uv_gradients(mesh: &Mesh, tri: [u32; 3]) -> Option<(V3, V3)> {
    let p = tri.map(|i| mesh.positions[i as usize]);
    let uv = tri.map(|i| mesh.uvs[i as usize]);
    let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
    let (du1, dv1) = (uv[1][0] - uv[0][0], uv[1][1] - uv[0][1]);
    let (du2, dv2) = (uv[2][0] - uv[0][0], uv[2][1] - uv[0][1]);
    let det = du1 * dv2 - du2 * dv1;
    if det.abs() < 1e-9 {
        return None;
    }
    let dpdu = scale(sub(scale(e1, dv2), scale(e2, dv1)), 1.0 / det);
    let dpdv = scale(sub(scale(e2, du1), scale(e1, du2)), 1.0 / det);
    Some((dpdu, dpdv))
}

/// Fraction of triangle corners whose frame agrees with the UV gradients of the triangle:
/// `T · ∂P/∂u > 0` and `B = w · cross(N, T)` with `B · (−∂P/∂v) > 0` (towards decreasing `v`,
/// the top of the image).
fn tangent_agreement(mesh: &Mesh) -> f64 {
    let (mut good, mut total) = (0usize, 0usize);
    for tri in &mesh.triangles {
        let Some((dpdu, dpdv)) = uv_gradients(mesh, *tri) else {
            continue;
        };
        for &i in tri {
            let t4 = mesh.tangents[i as usize];
            let t = [t4[0], t4[1], t4[2]];
            let b = scale(cross(mesh.normals[i as usize], t), t4[3]);
            total += 1;
            if dot(t, dpdu) > 0.0 && dot(b, scale(dpdv, -1.0)) > 0.0 {
                good += 1;
            }
        }
    }
    good as f64 / total.max(1) as f64
}

/// Fraction of triangles whose winding (counter-clockwise) agrees with their vertex normals.
fn winding_agreement(mesh: &Mesh) -> f64 {
    let good = mesh
        .triangles
        .iter()
        .filter(|t| {
            let p = t.map(|i| mesh.positions[i as usize]);
            let face = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let n = t.iter().fold([0.0; 3], |s, &i| {
                let v = mesh.normals[i as usize];
                [s[0] + v[0], s[1] + v[1], s[2] + v[2]]
            });
            dot(face, n) > 0.0
        })
        .count();
    good as f64 / mesh.triangles.len() as f64
}

/// The largest `u` extent of any triangle.
fn max_u_range(mesh: &Mesh) -> f32 {
    mesh.triangles
        .iter()
        .map(|t| {
            let u = t.map(|i| mesh.uvs[i as usize][0]);
            u.iter().cloned().fold(f32::MIN, f32::max) - u.iter().cloned().fold(f32::MAX, f32::min)
        })
        .fold(0.0, f32::max)
}

// ---------------------------------------------------------------- real files

#[test]
fn ugu_plane_obj_loads_with_generated_tangents() {
    let Some(path) = data_file("ugu_plane_obj", "ugu-primitives/plane/plane.obj") else {
        return;
    };
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert_eq!(mesh.name, "plane.obj");
    assert!(report.generated_tangents && !report.generated_uvs);
    assert!(mesh
        .uvs
        .iter()
        .flatten()
        .all(|c| (-1e-6..=1.0 + 1e-6).contains(c)));
    assert!(
        tangent_agreement(&mesh) > 0.999,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn ugu_icosphere_obj_has_consistent_frames() {
    let rel = "ugu-primitives/sphere/icosphere3_smart_uv.obj";
    let Some(path) = data_file("ugu_icosphere_obj", rel) else {
        return;
    };
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert!(report.generated_tangents);
    let (centre, radius) = mesh.bounding_sphere();
    assert!(
        len(centre) < 0.05 && (radius - 1.0).abs() < 0.05,
        "{centre:?} {radius}"
    );
    assert!(winding_agreement(&mesh) > 0.999);
    assert!(
        tangent_agreement(&mesh) > 0.99,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn spot_obj_loads_all_faces() {
    let Some(path) = data_file("spot_obj", "keenan-crane-spot/spot_triangulated.obj") else {
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let faces = text.lines().filter(|l| l.starts_with("f ")).count();
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert_eq!(mesh.triangles.len() + report.dropped_degenerate, faces);
    assert!(!report.generated_uvs);
    assert!(winding_agreement(&mesh) > 0.99);
    assert!(
        tangent_agreement(&mesh) > 0.99,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn normal_tangent_test_gltf_gets_mikktspace_tangents() {
    let rel = "gltf-sample-models/NormalTangentTest/glTF/NormalTangentTest.gltf";
    let Some(path) = data_file("normal_tangent_test_gltf", rel) else {
        return;
    };
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert!(report.generated_tangents && !report.generated_normals && !report.generated_uvs);
    assert_eq!(mesh.triangles.len() + report.dropped_degenerate, 7774);
    assert!(
        tangent_agreement(&mesh) > 0.99,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn two_sided_plane_gltf_keeps_its_tangents() {
    let rel = "gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane.gltf";
    let Some(path) = data_file("two_sided_plane_gltf", rel) else {
        return;
    };
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert!(!report.generated_tangents && !report.generated_normals);
    assert_eq!(mesh.triangles.len(), 2);
    // Kept exactly as in the file: T = −Z (along ∂P/∂u), w = +1. Note that this file's UVs
    // are mirrored (cross(N, T) points along +∂P/∂v), so its w = +1 disagrees with its own UVs
    // under the glTF convention that NormalTangentMirrorTest follows; we keep it all the same.
    assert!(mesh.tangents.iter().all(|t| *t == [0.0, 0.0, -1.0, 1.0]));
    for tri in &mesh.triangles {
        let (dpdu, _) = uv_gradients(&mesh, *tri).unwrap();
        assert!(dot(dpdu, [0.0, 0.0, -1.0]) > 0.0);
    }
}

#[test]
fn normal_tangent_mirror_test_keeps_both_handednesses() {
    let rel = "forge-gpu/NormalTangentMirrorTest/NormalTangentMirrorTest.gltf";
    let Some(path) = data_file("normal_tangent_mirror_test", rel) else {
        return;
    };
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert!(!report.generated_tangents);
    assert!(mesh.tangents.iter().any(|t| t[3] == 1.0));
    assert!(mesh.tangents.iter().any(|t| t[3] == -1.0));
    assert!(
        tangent_agreement(&mesh) > 0.99,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn bunny_ply_needs_a_projection() {
    let Some(path) = data_file("bunny_ply", "stanford-bunny/bun_zipper_res2.ply") else {
        return;
    };
    let e = load_mesh(&path, None).unwrap_err();
    assert!(
        matches!(e, IoError::MissingUvs { with_uvs: None, .. }),
        "{e}"
    );
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
    let msg = e.to_string();
    assert!(
        msg.contains("bun_zipper_res2.ply") && msg.ends_with("mesh has no texture coordinates"),
        "{msg}"
    );

    let (mesh, report) = load_mesh_report(&path, Some(UvProjection::Cylindrical)).unwrap();
    assert_valid(&mesh);
    assert!(report.generated_normals && report.generated_uvs && report.generated_tangents);
    assert_eq!(mesh.triangles.len() + report.dropped_degenerate, 16301);
    assert!(max_u_range(&mesh) < 0.5, "{}", max_u_range(&mesh));
    assert!(mesh
        .uvs
        .iter()
        .all(|uv| (0.0..2.0).contains(&uv[0]) && (0.0..=1.0).contains(&uv[1])));
    assert!(winding_agreement(&mesh) > 0.99);
}

// ---------------------------------------------------------------- small fixtures

#[test]
fn binary_little_endian_ply_reads_normals_and_flips_v() {
    let path = here("good_meshes/quad_binary_le.ply");
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert_eq!(
        report,
        LoadReport {
            generated_tangents: true,
            ..LoadReport::default()
        }
    );
    assert_eq!(mesh.triangles.len(), 2);
    // File t = 0 at y = 0 (bottom): v down makes it 1.
    let bottom_left = mesh
        .positions
        .iter()
        .position(|p| *p == [0.0, 0.0, 0.0])
        .unwrap();
    assert_eq!(mesh.uvs[bottom_left], [0.0, 1.0]);
    assert_eq!(tangent_agreement(&mesh), 1.0);
}

#[test]
fn gltf_node_transforms_mirror_and_translate() {
    let path = here("good_meshes/mirrored_instances.gltf");
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    assert_valid(&mesh);
    assert!(!report.generated_tangents && !report.generated_normals);
    assert_eq!(mesh.triangles.len(), 2);
    assert!(
        mesh.positions.contains(&[11.0, 0.0, 0.0]),
        "translated by (10, 0, 0)"
    );
    assert!(
        mesh.positions.contains(&[-1.0, 5.0, 0.0]),
        "mirrored in x under (0, 5, 0)"
    );
    // Winding stays counter-clockwise about the (unchanged) normal +Z.
    assert_eq!(winding_agreement(&mesh), 1.0);
    assert!(mesh.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    // The mirrored copy has T = −X and flipped handedness; both agree with their UVs.
    let mirrored = mesh.positions.iter().position(|p| p[0] < 0.0).unwrap();
    assert_eq!(mesh.tangents[mirrored], [-1.0, 0.0, 0.0, -1.0]);
    assert_eq!(tangent_agreement(&mesh), 1.0);
}

/// `mirrored_instances.gltf` with a material whose normal texture carries `transform` (the JSON
/// of a `KHR_texture_transform` object), written beside the test's temporary files.
fn with_texture_transform(name: &str, transform: &str) -> PathBuf {
    let base = std::fs::read_to_string(here("good_meshes/mirrored_instances.gltf")).unwrap();
    let body = base.trim_end().strip_suffix('}').unwrap();
    let text = format!(
        r#"{body},
 "materials": [{{ "normalTexture": {{ "index": 0, "extensions": {{ "KHR_texture_transform": {transform} }} }} }}],
 "textures": [{{ "source": 0 }}],
 "images": [{{ "uri": "normal.png" }}],
 "extensionsUsed": ["KHR_texture_transform"],
 "extensionsRequired": ["KHR_texture_transform"]
}}"#
    )
    .replacen(r#""mode": 4"#, r#""mode": 4, "material": 0"#, 1);
    let dir = std::env::temp_dir().join(format!("mipfit-mesh-tt-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, text).unwrap();
    path
}

/// KHR_texture_transform on the normal texture moves the mesh's UVs (where the chain is read):
/// `uv' = T R S uv`, the rotation counter-clockwise as the image is seen (the Sample Viewer's
/// and three.js's sense); it is accepted as a required extension; a malformed one is a
/// one-line decode error naming it.
#[test]
fn gltf_texture_transform_moves_the_uvs() {
    let (plain, _) = load_mesh_report(&here("good_meshes/mirrored_instances.gltf"), None).unwrap();
    let path = with_texture_transform(
        "moved",
        r#"{ "offset": [0.5, -0.25], "rotation": 1.5707963267948966, "scale": [2, 3] }"#,
    );
    let (moved, _) = load_mesh_report(&path, None).unwrap();
    assert_valid(&moved);
    assert_eq!(plain.positions, moved.positions);
    for (a, b) in plain.uvs.iter().zip(&moved.uvs) {
        // Scale (2u, 3v), a quarter turn (u, v) → (v, −u), then the offset.
        let want = [3.0 * a[1] + 0.5, -2.0 * a[0] - 0.25];
        assert!(
            (b[0] - want[0]).abs() < 1e-5 && (b[1] - want[1]).abs() < 1e-5,
            "{a:?} → {b:?}, want {want:?}"
        );
    }
    assert!(plain.uvs.iter().zip(&moved.uvs).any(|(a, b)| a != b));
    // The identity leaves them as they were.
    let path = with_texture_transform("identity", "{}");
    assert_eq!(load_mesh_report(&path, None).unwrap().0.uvs, plain.uvs);
    let path = with_texture_transform("bad", r#"{ "scale": [1, "two"] }"#);
    let err = load_mesh_report(&path, None).unwrap_err().to_string();
    assert!(
        err.contains("KHR_texture_transform.scale") && !err.contains('\n'),
        "{err}"
    );
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn obj_from_text_merges_objects_and_fans_quads() {
    let dir = std::env::temp_dir().join(format!("mipfit-mesh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two_objects.obj");
    let text = "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                f 1/1 2/2 3/3 4/4\no b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 5/1 6/2 7/4\n";
    std::fs::write(&path, text).unwrap();
    let (mesh, report) = load_mesh_report(&path, None).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_valid(&mesh);
    assert_eq!(mesh.triangles.len(), 3);
    assert!(report.generated_normals);
    assert!(mesh.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    // OBJ vt (0, 0) is the bottom-left: v flipped to 1.
    let origin = mesh
        .positions
        .iter()
        .position(|p| *p == [0.0, 0.0, 0.0])
        .unwrap();
    assert_eq!(mesh.uvs[origin], [0.0, 1.0]);
    assert_eq!(tangent_agreement(&mesh), 1.0);
}

// ---------------------------------------------------------------- built-ins

#[test]
fn every_builtin_is_valid_and_unknown_names_are_none() {
    for name in BUILTIN_MESHES {
        let mesh = builtin_mesh(name).unwrap_or_else(|| panic!("{name}"));
        assert_eq!(mesh.name, *name);
        assert_valid(&mesh);
        // The scanned bunny has creases where a face turns against its smoothed normals. Spot
        // is a real UV layout: at a few strongly distorted seam vertices a corner's averaged
        // (MikkTSpace) tangent disagrees with a sliver triangle's own UV gradient (measured
        // 0.9989 of corners agree).
        let (winding, frames) = match *name {
            "bunny" => (0.99, 0.99),
            "spot" => (0.999, 0.998),
            _ => (0.999, 0.999),
        };
        let w = winding_agreement(&mesh);
        assert!(w > winding, "{name}: winding agreement {w}");
        let t = tangent_agreement(&mesh);
        assert!(t > frames, "{name}: tangent agreement {t}");
    }
    assert!(builtin_mesh("teapot").is_none());
}

#[test]
fn plane_frame_is_x_right_y_up() {
    let mesh = builtin_mesh("plane").unwrap();
    assert_eq!(mesh.triangles.len(), 2 * 16 * 16);
    let top_left = mesh
        .positions
        .iter()
        .position(|p| *p == [-1.0, 1.0, 0.0])
        .unwrap();
    assert_eq!(mesh.uvs[top_left], [0.0, 0.0]);
    assert_flat_frame(&mesh, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    assert_eq!(tangent_agreement(&mesh), 1.0);
}

/// Every vertex of a flat mesh has normal `n`, tangent `t` and bitangent `b` (`B = w N×T`).
fn assert_flat_frame(mesh: &Mesh, n: V3, t: V3, b: V3) {
    for (i, t4) in mesh.tangents.iter().enumerate() {
        assert_eq!(mesh.normals[i], n);
        let tangent = [t4[0], t4[1], t4[2]];
        let bitangent = scale(cross(n, tangent), t4[3]);
        assert!(dot(tangent, t) > 0.9999, "T = {t4:?}");
        assert!(dot(bitangent, b) > 0.9999, "B = {bitangent:?}");
    }
}

#[test]
fn floor_tiles_the_texture_once_per_unit_with_x_right_and_minus_z_up() {
    let mesh = builtin_mesh("floor").unwrap();
    let [cols, rows] = mipfit_mesh::FLOOR_TILES;
    assert_eq!(mesh.triangles.len(), (2 * cols * rows) as usize);
    let (lo, hi) = mesh
        .uvs
        .iter()
        .fold(([f32::MAX; 2], [f32::MIN; 2]), |(lo, hi), uv| {
            (
                [lo[0].min(uv[0]), lo[1].min(uv[1])],
                [hi[0].max(uv[0]), hi[1].max(uv[1])],
            )
        });
    assert_eq!((lo, hi), ([0.0, 0.0], [cols as f32, rows as f32]));
    assert_flat_frame(&mesh, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
    // One unit of floor is one repeat of the texture.
    let (c, r) = mesh.bounding_sphere();
    assert!(dot(c, c).sqrt() < 1e-6);
    let want = ((cols * cols + rows * rows) as f32).sqrt() / 2.0;
    assert!((r - want).abs() < 1e-4, "radius {r}, want {want}");
}

#[test]
fn spot_builtin_is_centred_unit_with_its_own_uvs() {
    let mesh = builtin_mesh("spot").unwrap();
    assert_eq!(mesh.triangles.len(), 5856);
    let (c, r) = mesh.bounding_sphere();
    assert!(
        dot(c, c).sqrt() < 0.05 && (r - 1.0).abs() < 0.05,
        "centre {c:?}, radius {r}"
    );
    // Its own layout, not a projection: the UVs span the file's ranges.
    let umin = mesh.uvs.iter().map(|uv| uv[0]).fold(f32::MAX, f32::min);
    assert!((umin + 0.052).abs() < 0.01, "u min {umin}");
}

#[test]
fn sphere_frames_follow_u_and_point_up_without_seam_triangles() {
    let mesh = builtin_mesh("sphere").unwrap();
    assert_eq!(
        mesh.triangles.len(),
        2 * 64 * 32 - 2 * 64,
        "one triangle per pole segment"
    );
    assert!(max_u_range(&mesh) < 0.5, "{}", max_u_range(&mesh));
    assert!(
        mesh.uvs.iter().all(|uv| (0.0..=1.0).contains(&uv[0])),
        "u runs 0..1"
    );
    assert_eq!(tangent_agreement(&mesh), 1.0);
    // At the front (+Z, u = 0.5, equator) T = +X and B = +Y.
    let front = mesh
        .positions
        .iter()
        .position(|p| (p[2] - 1.0).abs() < 1e-6)
        .expect("a vertex at (0, 0, 1)");
    let t = mesh.tangents[front];
    assert!((mesh.uvs[front][0] - 0.5).abs() < 1e-6 && (mesh.uvs[front][1] - 0.5).abs() < 1e-6);
    assert!(t[0] > 0.999 && t[3] == 1.0, "{t:?}");
    for (i, p) in mesh.positions.iter().enumerate() {
        assert!((len(*p) - 1.0).abs() < 1e-5 && dot(*p, mesh.normals[i]) > 0.9999);
    }
}

#[test]
fn cylindrical_uvs_on_the_sphere_match_the_builtin_layout_and_split_the_seam() {
    let builtin = builtin_mesh("sphere").unwrap();
    let mut mesh = builtin.clone();
    generate_uvs(&mut mesh, UvProjection::Spherical);
    assert_valid(&mesh);
    assert!(max_u_range(&mesh) < 0.5, "{}", max_u_range(&mesh));
    assert!(tangent_agreement(&mesh) > 0.99);
    // Away from the seam and the poles the projection reproduces the built-in UVs.
    for (i, uv) in builtin.uvs.iter().enumerate() {
        if (0.1..0.9).contains(&uv[0]) && (0.1..0.9).contains(&uv[1]) {
            let got = mesh.uvs[i];
            assert!(
                (got[0] - uv[0]).abs() < 1e-4 && (got[1] - uv[1]).abs() < 1e-4,
                "{i}"
            );
        }
    }
    // Pole vertices (exactly on the axis) take the mean u of their triangle's other corners.
    let mut poles = 0;
    for tri in &mesh.triangles {
        for k in 0..3 {
            let p = mesh.positions[tri[k] as usize];
            if p[0] == 0.0 && p[2] == 0.0 {
                poles += 1;
                let others = [tri[(k + 1) % 3], tri[(k + 2) % 3]].map(|i| mesh.uvs[i as usize][0]);
                let mean = 0.5 * (others[0] + others[1]);
                assert!((mesh.uvs[tri[k] as usize][0] - mean).abs() < 1e-5);
            }
        }
    }
    assert_eq!(poles, 2 * 64);
    let mut cyl = builtin;
    generate_uvs(&mut cyl, UvProjection::Cylindrical);
    assert_valid(&cyl);
    assert!(max_u_range(&cyl) < 0.5);
}

#[test]
fn bunny_builtin_is_centred_unit_and_stripes_run_vertically() {
    let mesh = builtin_mesh("bunny").unwrap();
    let (centre, radius) = mesh.bounding_sphere();
    assert!(
        len(centre) < 1e-5 && (radius - 1.0).abs() < 1e-5,
        "{centre:?} {radius}"
    );
    assert!(max_u_range(&mesh) < 0.5, "{}", max_u_range(&mesh));
    // Upright: v = 0 at the top of the bunny (largest y), v = 1 at its base.
    let top = (0..mesh.positions.len())
        .max_by(|&a, &b| mesh.positions[a][1].total_cmp(&mesh.positions[b][1]))
        .unwrap();
    assert!(mesh.uvs[top][1] < 1e-6);
    assert!(
        tangent_agreement(&mesh) > 0.99,
        "{}",
        tangent_agreement(&mesh)
    );
}

#[test]
fn bounding_sphere_of_the_plane_and_of_nothing() {
    let (c, r) = builtin_mesh("plane").unwrap().bounding_sphere();
    assert_eq!(c, [0.0, 0.0, 0.0]);
    assert!((r - 2f32.sqrt()).abs() < 1e-6);
    let (c, r) = builtin_mesh("torus").unwrap().bounding_sphere();
    assert!(len(c) < 1e-6 && (r - 1.4).abs() < 1e-5, "{c:?} {r}");
    let empty = Mesh {
        name: "empty".into(),
        positions: vec![],
        normals: vec![],
        uvs: vec![],
        tangents: vec![],
        triangles: vec![],
    };
    assert_eq!(empty.bounding_sphere(), ([0.0; 3], 0.0));
}

// ---------------------------------------------------------------- bad input

/// The expected error variant of each file in `tests/bad_meshes/`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    Io,
    Decode,
    Unsupported,
    Invalid,
    MissingUvs,
    TooLarge,
}

fn variant(e: &IoError) -> Expect {
    match e {
        IoError::Io { .. } => Expect::Io,
        IoError::Decode { .. } => Expect::Decode,
        IoError::Unsupported { .. } => Expect::Unsupported,
        IoError::InvalidInput { .. } => Expect::Invalid,
        IoError::MissingUvs { .. } => Expect::MissingUvs,
        IoError::TooLarge { .. } => Expect::TooLarge,
        other => panic!("unexpected error variant {other:?}"),
    }
}

#[test]
fn bad_input_corpus_is_refused_cleanly() {
    let cases: &[(&str, Expect, &str)] = &[
        ("empty.obj", Expect::Decode, "empty"),
        ("truncated.obj", Expect::Decode, "OBJ"),
        ("nan_vertex.obj", Expect::Invalid, "vertex 1"),
        ("index_out_of_range.obj", Expect::Decode, "out of bounds"),
        ("relative_index_before_start.obj", Expect::Decode, "line 5"),
        ("only_degenerate.obj", Expect::Invalid, "2 degenerate"),
        ("no_uvs.obj", Expect::MissingUvs, "no texture coordinates"),
        ("corrupt.glb", Expect::Decode, "glTF"),
        ("missing_bin.gltf", Expect::Io, "missing_buffer.bin"),
        ("lines_mode.gltf", Expect::Unsupported, "TRIANGLES"),
        (
            "position_accessor_out_of_range.gltf",
            Expect::Decode,
            "POSITION accessor 5",
        ),
        (
            "draco_required.gltf",
            Expect::Unsupported,
            "KHR_draco_mesh_compression",
        ),
        ("truncated_binary.ply", Expect::Decode, "truncated"),
        (
            "accessor_count_exceeds_buffer.gltf",
            Expect::Decode,
            "POSITION accessor declares 1000000000 elements",
        ),
        (
            "sparse_huge_count.gltf",
            Expect::TooLarge,
            "loading 4000000000 vertices",
        ),
        ("mesh.stl", Expect::Unsupported, ".stl"),
    ];
    let listed: Vec<_> = std::fs::read_dir(here("bad_meshes"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != "README.md")
        .collect();
    assert_eq!(
        listed.len(),
        cases.len(),
        "every corpus file has a case: {listed:?}"
    );
    for &(file, expect, needle) in cases {
        let path = here("bad_meshes").join(file);
        let result = catch_unwind(AssertUnwindSafe(|| load_mesh(&path, None)));
        let e = match result {
            Err(_) => panic!("{file}: panicked"),
            Ok(Ok(_)) => panic!("{file}: loaded"),
            Ok(Err(e)) => e,
        };
        let msg = e.to_string();
        assert_eq!(variant(&e), expect, "{file}: {msg}");
        assert!(
            !msg.contains('\n') && !msg.contains('\r'),
            "{file}: {msg:?}"
        );
        assert!(msg.contains(file), "{file}: {msg}");
        assert!(msg.contains(needle), "{file}: {msg} lacks {needle:?}");
        let kind = if expect == Expect::Io {
            ErrorKind::Io
        } else {
            ErrorKind::InvalidInput
        };
        assert_eq!(e.kind(), kind, "{file}");
    }
}

#[test]
fn no_uvs_obj_loads_with_a_projection() {
    let path = here("bad_meshes/no_uvs.obj");
    for &projection in <UvProjection as mipfit_core::Named>::ALL {
        let (mesh, report) = load_mesh_report(&path, Some(projection)).unwrap();
        assert_valid(&mesh);
        assert!(report.generated_uvs, "{projection}");
    }
}

#[test]
fn missing_file_and_directory_are_io_errors() {
    let e = load_mesh(Path::new("/nonexistent/mipfit/mesh.obj"), None).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io, "{e}");
    assert!(e.to_string().contains("mesh.obj"), "{e}");
    let dir = std::env::temp_dir().join(format!("mipfit-mesh-dir-{}.obj", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let e = load_mesh(&dir, None).unwrap_err();
    std::fs::remove_dir(&dir).ok();
    assert_eq!(e.kind(), ErrorKind::Io, "{e}");
}

// ---------------------------------------------------------------- memory budget

/// Runs `f`, requiring it to return within a second.
fn quickly<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    let took = start.elapsed();
    assert!(took < Duration::from_secs(1), "{what} took {took:?}");
    out
}

#[test]
fn absurd_declared_counts_are_refused_before_allocation() {
    // mipfit-io's corpus: a 190-byte binary PLY declaring four billion vertices.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../mipfit-io/tests/bad/huge-vertex-count.ply");
    let e = quickly("huge PLY", || load_mesh(&path, None)).unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
    assert!(
        e.to_string().contains(
            "truncated PLY: the header declares 4000000000 vertex, 1 face elements, at least \
             48000000001 bytes of data, but 12 bytes follow it"
        ),
        "{e}"
    );
    // The sparse glTF accessor: no buffer bounds its count, the budget does.
    let sparse = here("bad_meshes/sparse_huge_count.gltf");
    let e = quickly("sparse glTF", || load_mesh(&sparse, None)).unwrap_err();
    assert!(
        e.to_string().contains("would need 417.2 GiB of memory"),
        "{e}"
    );
    assert!(
        e.to_string().contains("more than the limit of 4.0 GiB"),
        "{e}"
    );
}

/// The estimate of loading `path`, from the `TooLarge` error of a budget that only the file
/// itself fits.
fn estimate(path: &Path, uv: Option<UvProjection>) -> u64 {
    let options = LoadOptions {
        uv,
        limits: MeshLimits {
            max_bytes: std::fs::metadata(path).unwrap().len(),
        },
    };
    match load_mesh_report_with(path, &options) {
        Err(IoError::TooLarge { needed_bytes, .. }) => needed_bytes,
        other => panic!("{}: {other:?}", path.display()),
    }
}

#[test]
fn real_meshes_fit_the_default_budget_and_a_small_one_refuses_them() {
    let cases = [
        (
            "stanford-bunny/bun_zipper.ply",
            Some(UvProjection::Cylindrical),
        ),
        ("gltf-sample-models/Lantern/glTF/Lantern.gltf", None),
        ("keenan-crane-spot/spot_triangulated.obj", None),
    ];
    for (rel, uv) in cases {
        let Some(path) = data_file("budget", rel) else {
            return;
        };
        let needed = estimate(&path, uv);
        let file = std::fs::metadata(&path).unwrap().len();
        println!(
            "{rel}: estimate {needed} bytes ({:.1} MiB), file {file}",
            needed as f64 / 1048576.0
        );
        assert!(
            needed > file && needed < MeshLimits::DEFAULT_MAX_BYTES / 64,
            "{rel}: {needed}"
        );
        // Just enough loads; one byte less is refused, naming what was counted.
        let options = |max_bytes| LoadOptions {
            uv,
            limits: MeshLimits { max_bytes },
        };
        load_mesh_report_with(&path, &options(needed)).unwrap();
        let e = load_mesh_report_with(&path, &options(needed - 1)).unwrap_err();
        assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("loading "), "{e}");
        assert!(
            !e.to_string().contains("--"),
            "no CLI flag in library errors: {e}"
        );
    }
}
