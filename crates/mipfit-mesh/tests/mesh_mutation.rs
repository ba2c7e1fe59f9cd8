//! Mutation test of the mesh loaders: deterministic mutations (byte flips, truncations, line
//! duplications, deletions and swaps, numbers replaced with nan/inf/huge/−1/0) of small valid
//! OBJ, PLY and glTF files, each loaded from a temporary file. No mutation may panic, every error
//! must be one line naming the file, and every mesh that loads must satisfy the invariants
//! (finite, indices in range, unit normals and tangents, |w| = 1).
//!
//! Set `MIPFIT_MESH_MUTANTS_SCALE=N` to run N times as many mutants (same seeds, longer run).
//!
//! The mutations come from a fixed-seed SplitMix64, so a failure names a reproducible case
//! (`<format> #<k>: <mutations>`); a crash found here becomes a file in `tests/bad_meshes/`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use mipfit_mesh::{load_mesh, Mesh, UvProjection};

/// A small valid OBJ: two objects, quads and triangles, `v/vt/vn`, `v//vn`, relative indices.
const BASE_OBJ: &str = "\
# mutation base
mtllib none.mtl
o quad
v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl a
f 1/1/1 2/2/1 3/3/1 4/4/1
o roof
v 0 2 0.5
v -1 1 1
v 1 1 1
vt 0.5 1
vn 0 0.447 0.894
f 5/5/2 6/1/2 7/2/2
f -3/5/2 -1/3/2 4/4/2
";

/// A small valid ASCII PLY quad with normals and UVs.
const BASE_PLY: &str = "\
ply
format ascii 1.0
comment mutation base
element vertex 4
property float x
property float y
property float z
property float nx
property float ny
property float nz
property float s
property float t
element face 2
property list uchar int vertex_indices
end_header
0 0 0 0 0 1 0 0
1 0 0 0 0 1 1 0
1 1 0 0 0 1 1 1
0 1 0 0 0 1 0 1
3 0 1 2
3 0 2 3
";

fn base_gltf() -> String {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/good_meshes/mirrored_instances.gltf");
    std::fs::read_to_string(path).unwrap()
}

/// The workspace's deterministic generator.
use mipfit_core::random::SplitMix64 as SplitMix;

const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "-1",
    "0",
    "-0",
    "4294967296",
    "99999999999",
    "-2147483648",
    "1e-45",
    "3.5",
    "65535",
];

/// Applies one random mutation to `bytes`; returns its description. With `numbers_first`, two
/// thirds of the mutations replace numbers (for formats such as glTF whose structure most byte
/// edits break before the interesting checks).
fn mutate(bytes: &mut Vec<u8>, rng: &mut SplitMix, numbers_first: bool) -> String {
    if numbers_first && rng.below(3) > 0 {
        return replace_number(bytes, rng);
    }
    if bytes.is_empty() {
        bytes.push(b'\n');
        return "empty: add a newline".into();
    }
    match rng.below(7) {
        0 => {
            let i = rng.below(bytes.len());
            let bit = 1u8 << rng.below(8);
            bytes[i] ^= bit;
            format!("flip bit {bit:#x} of byte {i}")
        }
        1 => {
            let at = rng.below(bytes.len());
            bytes.truncate(at);
            format!("truncate at {at}")
        }
        2 => edit_lines(bytes, rng, |lines, rng| {
            let i = rng.below(lines.len());
            let line = lines[i].clone();
            lines.insert(i, line);
            format!("duplicate line {i}")
        }),
        3 => edit_lines(bytes, rng, |lines, rng| {
            let i = rng.below(lines.len());
            lines.remove(i);
            format!("delete line {i}")
        }),
        4 => edit_lines(bytes, rng, |lines, rng| {
            let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
            lines.swap(i, j);
            format!("swap lines {i} and {j}")
        }),
        5 => replace_number(bytes, rng),
        _ => {
            let i = rng.below(bytes.len() + 1);
            let b = [0u8, 0xFF, b'/', b' ', b'\n', b'-', b'9', b'{', b'"'][rng.below(9)];
            bytes.insert(i, b);
            format!("insert byte {b:#x} at {i}")
        }
    }
}

fn edit_lines(
    bytes: &mut Vec<u8>,
    rng: &mut SplitMix,
    edit: impl FnOnce(&mut Vec<Vec<u8>>, &mut SplitMix) -> String,
) -> String {
    let mut lines: Vec<Vec<u8>> = bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    let what = edit(&mut lines, rng);
    *bytes = lines.join(&b'\n');
    what
}

/// Replaces the k-th numeric token (a run of digits, signs, dots and exponents) by a hostile one.
fn replace_number(bytes: &mut Vec<u8>, rng: &mut SplitMix) -> String {
    let is_num = |b: u8| b.is_ascii_digit() || b == b'-' || b == b'.' || b == b'e';
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphabetic()) {
            let start = if i > 0 && bytes[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            let mut end = i;
            while end < bytes.len() && is_num(bytes[end]) {
                end += 1;
            }
            tokens.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    if tokens.is_empty() {
        return "no number to replace".into();
    }
    let (start, end) = tokens[rng.below(tokens.len())];
    let with = REPLACEMENTS[rng.below(REPLACEMENTS.len())];
    let old = String::from_utf8_lossy(&bytes[start..end]).into_owned();
    bytes.splice(start..end, with.bytes());
    format!("replace {old} at {start} with {with}")
}

/// The invariants every loaded mesh must satisfy, checked here independently of the crate.
fn invariant_violation(mesh: &Mesh) -> Option<String> {
    let n = mesh.positions.len();
    if mesh.triangles.is_empty() {
        return Some("no triangles".into());
    }
    if [mesh.normals.len(), mesh.uvs.len(), mesh.tangents.len()] != [n; 3] {
        return Some("attribute lengths differ".into());
    }
    let len = |v: &[f32]| v.iter().map(|c| c * c).sum::<f32>().sqrt();
    for i in 0..n {
        let all = [
            &mesh.positions[i][..],
            &mesh.normals[i],
            &mesh.uvs[i],
            &mesh.tangents[i],
        ];
        if !all.iter().all(|a| a.iter().all(|c| c.is_finite())) {
            return Some(format!("vertex {i} not finite"));
        }
        if (len(&mesh.normals[i]) - 1.0).abs() > 1e-3 {
            return Some(format!("normal {i} not unit: {:?}", mesh.normals[i]));
        }
        let t = mesh.tangents[i];
        if (len(&t[..3]) - 1.0).abs() > 1e-3 || t[3].abs() != 1.0 {
            return Some(format!("tangent {i} invalid: {t:?}"));
        }
    }
    mesh.triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= n))
        .map(|t| format!("triangle {t:?} out of range"))
}

struct Outcome {
    loaded: usize,
    refused: usize,
    failures: Vec<String>,
}

/// Loads `count` mutants of `base` (extension `ext`) from files in `dir`.
fn run_mutants(dir: &Path, ext: &str, base: &[u8], count: usize, seed: u64) -> Outcome {
    let numbers_first = ext == "gltf";
    let mut rng = SplitMix(seed);
    let mut out = Outcome {
        loaded: 0,
        refused: 0,
        failures: Vec::new(),
    };
    let projections = [
        None,
        Some(UvProjection::Cylindrical),
        Some(UvProjection::Spherical),
    ];
    for k in 0..count {
        let mut bytes = base.to_vec();
        let steps = 1 + rng.below(3);
        let what: Vec<String> = (0..steps)
            .map(|_| mutate(&mut bytes, &mut rng, numbers_first))
            .collect();
        let case = format!("{ext} #{k}: {}", what.join(", "));
        let path: PathBuf = dir.join(format!("mutant_{k}.{ext}"));
        std::fs::write(&path, &bytes).unwrap();
        let uv = projections[k % projections.len()];
        match catch_unwind(AssertUnwindSafe(|| load_mesh(&path, uv))) {
            Err(_) => out.failures.push(format!("{case}: panicked")),
            Ok(Ok(mesh)) => {
                out.loaded += 1;
                if let Some(v) = invariant_violation(&mesh) {
                    out.failures.push(format!("{case}: {v}"));
                }
            }
            Ok(Err(e)) => {
                out.refused += 1;
                let msg = e.to_string();
                let name = path.file_name().unwrap().to_str().unwrap();
                if msg.contains('\n') || !msg.contains(name) {
                    out.failures.push(format!("{case}: bad message {msg:?}"));
                }
            }
        }
        std::fs::remove_file(&path).ok();
    }
    out
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("mipfit-mesh-mutation-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `count` mutants (times `MIPFIT_MESH_MUTANTS_SCALE`, default 1, for longer local runs).
fn check(tag: &str, ext: &str, base: &[u8], count: usize, seed: u64) {
    let scale: usize = std::env::var("MIPFIT_MESH_MUTANTS_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let count = count * scale.max(1);
    let dir = temp_dir(tag);
    assert!(
        load_mesh(
            &{
                let p = dir.join(format!("base.{ext}"));
                std::fs::write(&p, base).unwrap();
                p
            },
            None
        )
        .is_ok(),
        "the unmutated {ext} base loads"
    );
    let out = run_mutants(&dir, ext, base, count, seed);
    std::fs::remove_dir_all(&dir).ok();
    println!(
        "{ext}: {count} mutants, {} loaded, {} refused",
        out.loaded, out.refused
    );
    assert!(
        out.failures.is_empty(),
        "{} failures:\n{}",
        out.failures.len(),
        out.failures.join("\n")
    );
    assert!(
        out.loaded > 0 && out.refused > 0,
        "mutations should both load and fail"
    );
}

#[test]
fn obj_mutants_never_panic_and_load_only_valid_meshes() {
    check("obj", "obj", BASE_OBJ.as_bytes(), 400, 0x0b1_5eed);
}

#[test]
fn ply_mutants_never_panic_and_load_only_valid_meshes() {
    check("ply", "ply", BASE_PLY.as_bytes(), 200, 0x91_5eed);
}

#[test]
fn gltf_mutants_never_panic_and_load_only_valid_meshes() {
    check("gltf", "gltf", base_gltf().as_bytes(), 200, 0x61_7f5eed);
}
