//! glTF 2.0 meshes (`.gltf` with external or data-URI buffers, `.glb`), through the `gltf` crate.
//!
//! Based on: the glTF 2.0 specification (Khronos, 2021): §3.5 (scenes, node hierarchy and
//! transforms), §3.7.2 (mesh primitives and attribute types), §3.9.3 (normal textures: `+Y` up,
//! `TEXCOORD_n` of the texture), and "when the determinant of the node's global transform is
//! negative, the winding order is clockwise".
//!
//! Every `TRIANGLES` primitive of every mesh instanced by the default scene (else the first
//! scene; a file without scenes: every mesh once, untransformed) is merged into one mesh:
//! positions by the node's world matrix `M`, normals by `(M₃⁻¹)ᵀ`, tangents by `M₃` with `w`
//! multiplied by `sign(det M₃)`; triangles are reversed where `det M₃ < 0`. Instances with a
//! singular transform (scale 0) are skipped. Images are not decoded (only buffers are read), so
//! a missing texture does not prevent loading the geometry.
//!
//! Before any buffer is read, the memory estimate (see [`crate::limits`]: the buffers, and the
//! vertices and triangles of every drawn instance) is checked against the budget; before an
//! accessor is read, it must lie within its buffer view and the view within its buffer (also a
//! sparse accessor's indices and values), so that no count is trusted that the buffers cannot
//! back.
//!
//! Limitations: other primitive modes, `KHR_mesh_quantization`, Draco/meshopt compression,
//! skinning and morph targets are not read; UVs come from the one set the material's normal
//! texture uses (default `TEXCOORD_0`, or its `KHR_texture_transform`'s `texCoord`), moved by
//! its `KHR_texture_transform` ([`UvTransform`]), so that the chain is read where the normal
//! texture is; the material's other textures are read at the same UVs.

use std::path::{Path, PathBuf};

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::{Data, Source};
use ::gltf::mesh::{Mode, Semantic};
use ::gltf::{Accessor, Document, Primitive};
use glam::{Mat3, Mat4, Vec3};
use mipfit_io::IoError;

use super::limits::{self, MeshLimits};
use super::obj::file_name;
use super::{decode_error, unsupported_error, RawMesh};

/// Deepest node hierarchy read (deeper ones are taken for cycles).
const MAX_NODE_DEPTH: usize = 64;
/// Most mesh instances read (guards against exponential instancing in a node DAG).
const MAX_INSTANCES: usize = 1 << 16;

/// Parses a glTF or GLB file already read into memory; external buffers are read relative to
/// the directory of `path`.
///
/// # Errors
/// [`IoError::Io`] when a referenced buffer file cannot be read; [`IoError::Unsupported`] for
/// non-triangle primitives or unsupported required extensions; [`IoError::Decode`] for invalid
/// JSON/GLB, short buffers, accessors of the wrong type or out of range (larger than their
/// buffer view), and bad indices; [`IoError::TooLarge`] when the estimate exceeds `limits`.
pub(crate) fn parse_gltf(
    bytes: &[u8],
    path: &Path,
    limits: &MeshLimits,
) -> Result<RawMesh, IoError> {
    let (document, blob) = parse_document(bytes, path)?;
    let instances = mesh_instances(&document, path)?;
    check_budget(&document, &instances, bytes.len() as u64, path, limits)?;
    let buffers = load_buffers(&document, blob, path)?;
    let mut parts = GltfParts::default();
    for (mesh, world) in instances {
        for primitive in mesh.primitives() {
            parts.append(mesh.index(), &primitive, world, &buffers, path)?;
        }
    }
    Ok(parts.into_raw(file_name(path)))
}

/// Parses and validates the JSON (and the GLB container).
///
/// `gltf-json` 1.4's validation indexes the accessor of every `POSITION` attribute without a
/// bounds check (a panic on a bad index), so those indices are checked before it runs.
fn parse_document(bytes: &[u8], path: &Path) -> Result<(Document, Option<Vec<u8>>), IoError> {
    let gltf =
        ::gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| gltf_error(path, e))?;
    let json = gltf.document.into_json();
    if let Some(name) = json
        .extensions_required
        .iter()
        .find(|e| !readable_required(e))
    {
        return Err(unsupported_error(
            path,
            format!("required glTF extension {name}"),
        ));
    }
    let accessors = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = ::gltf::json::validation::Checked::Valid(Semantic::Positions);
            if let Some(index) = primitive.attributes.get(&position) {
                if index.value() >= accessors {
                    let message = format!(
                        "mesh {m} primitive {p}: POSITION accessor {} does not exist ({accessors} accessors)",
                        index.value()
                    );
                    return Err(decode_error(path, message));
                }
            }
        }
    }
    let document = Document::from_json(json).map_err(|e| gltf_error(path, e))?;
    Ok((document, gltf.blob))
}

/// Required extensions the loader can honour: those that do not change geometry or UVs
/// (materials, lights, image formats), and `KHR_texture_transform`, which it applies.
fn readable_required(extension: &str) -> bool {
    extension.starts_with("KHR_materials_")
        || matches!(
            extension,
            "KHR_lights_punctual"
                | "KHR_texture_basisu"
                | "EXT_texture_webp"
                | "EXT_texture_avif"
                | TEXTURE_TRANSFORM
        )
}

/// The extension that moves, turns and scales a texture's UVs.
const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";

/// `KHR_texture_transform` on a texture reference: `uv' = T R S uv` (offset, rotation,
/// scale; the glTF extension's order) and the `texCoord` that overrides the reference's own.
///
/// The rotation turns UVs counter-clockwise as the image is seen (v down):
/// `u' = cos r · u + sin r · v`, `v' = −sin r · u + cos r · v`, the sense of the glTF Sample
/// Viewer and three.js (`Matrix3.setUvTransform`) that the Khronos TextureTransformTest model
/// checks. (The extension's GLSL listing, read column-major, turns the other way; its text
/// and those implementations agree on this one.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: [f32; 2],
    pub rotation: f32,
    pub scale: [f32; 2],
    pub tex_coord: Option<u32>,
}

impl UvTransform {
    pub const IDENTITY: UvTransform = UvTransform {
        offset: [0.0, 0.0],
        rotation: 0.0,
        scale: [1.0, 1.0],
        tex_coord: None,
    };

    /// The transform an extension object gives (`None`: the identity).
    ///
    /// # Errors
    /// A message when a member has the wrong type or is not finite.
    pub fn of(ext: Option<&::gltf::json::Value>) -> Result<UvTransform, String> {
        let Some(ext) = ext else {
            return Ok(UvTransform::IDENTITY);
        };
        let pair = |key: &str, default: [f32; 2]| -> Result<[f32; 2], String> {
            let Some(v) = ext.get(key) else {
                return Ok(default);
            };
            if let Some([x, y]) = v.as_array().map(|a| a.as_slice()) {
                if let (Some(x), Some(y)) = (x.as_f64(), y.as_f64()) {
                    if x.is_finite() && y.is_finite() {
                        return Ok([x as f32, y as f32]);
                    }
                }
            }
            Err(format!(
                "{TEXTURE_TRANSFORM}.{key} is not two finite numbers"
            ))
        };
        let rotation = match ext.get("rotation") {
            None => 0.0,
            Some(v) => match v.as_f64() {
                Some(r) if r.is_finite() => r as f32,
                _ => {
                    return Err(format!(
                        "{TEXTURE_TRANSFORM}.rotation is not a finite number"
                    ))
                }
            },
        };
        let tex_coord = match ext.get("texCoord") {
            None => None,
            Some(v) => match v.as_u64().and_then(|t| u32::try_from(t).ok()) {
                Some(t) => Some(t),
                None => return Err(format!("{TEXTURE_TRANSFORM}.texCoord is not a set index")),
            },
        };
        Ok(UvTransform {
            offset: pair("offset", [0.0, 0.0])?,
            rotation,
            scale: pair("scale", [1.0, 1.0])?,
            tex_coord,
        })
    }

    /// The typed transform `gltf` gives a texture info (with its feature
    /// `KHR_texture_transform`; a normal texture's stays JSON, read by [`UvTransform::of`]).
    pub fn of_info(t: ::gltf::texture::TextureTransform) -> UvTransform {
        UvTransform {
            offset: t.offset(),
            rotation: t.rotation(),
            scale: t.scale(),
            tex_coord: t.tex_coord(),
        }
    }

    /// Where a texture reference with its own set `set` is read under this transform: the set
    /// (`texCoord` here overriding it) and the transform without its `texCoord`.
    pub fn reading(self, set: u32) -> (u32, UvTransform) {
        (
            self.tex_coord.unwrap_or(set),
            UvTransform {
                tex_coord: None,
                ..self
            },
        )
    }

    /// `T R S uv`.
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        if self.offset == [0.0, 0.0] && self.rotation == 0.0 && self.scale == [1.0, 1.0] {
            return uv;
        }
        let (s, c) = self.rotation.sin_cos();
        let (u, v) = (uv[0] * self.scale[0], uv[1] * self.scale[1]);
        [
            c * u + s * v + self.offset[0],
            -s * u + c * v + self.offset[1],
        ]
    }
}

/// Maps a document-level `gltf` error: unsupported required extensions are
/// [`IoError::Unsupported`], the rest [`IoError::Decode`].
fn gltf_error(path: &Path, e: ::gltf::Error) -> IoError {
    use ::gltf::json::validation::Error as V;
    if let ::gltf::Error::Validation(errors) = &e {
        if let Some((at, _)) = errors.iter().find(|(_, err)| *err == V::Unsupported) {
            return unsupported_error(path, format!("glTF feature at {at}"));
        }
    }
    decode_error(path, format!("not a valid glTF file: {e}"))
}

/// Checks that every accessor of a drawn primitive lies within its buffer view, then estimates
/// what loading takes (see [`crate::limits`]) from the declared counts: the file, the buffers
/// (the larger of the declared and the actual length of an external file), and per drawn
/// instance the `POSITION` count and the index count of every primitive.
///
/// # Errors
/// [`IoError::Decode`] for an accessor larger than its view (see `check_bounds`);
/// [`IoError::TooLarge`].
fn check_budget(
    document: &Document,
    instances: &[(::gltf::Mesh, Mat4)],
    file_len: u64,
    path: &Path,
    limits: &MeshLimits,
) -> Result<(), IoError> {
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let buffers = document
        .buffers()
        .map(|b| {
            let actual = match b.source() {
                Source::Uri(uri) if !uri.starts_with("data:") => {
                    std::fs::metadata(base.join(percent_decode(uri))).map_or(0, |m| m.len())
                }
                _ => 0,
            };
            (b.length() as u64).max(actual)
        })
        .fold(0u64, u64::saturating_add);
    let (mut vertices, mut indices) = (0u64, 0u64);
    for (mesh, _) in instances {
        for primitive in mesh.primitives() {
            // A count its buffer cannot back is a corrupt file, whatever the budget.
            let at = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            for (semantic, accessor) in primitive.attributes() {
                if accessor.count() > 0 {
                    check_bounds(&accessor, &semantic.to_string(), path, &at)?;
                }
            }
            if let Some(accessor) = primitive.indices().filter(|a| a.count() > 0) {
                check_bounds(&accessor, "indices", path, &at)?;
            }
            let n = primitive
                .get(&Semantic::Positions)
                .map_or(0, |a| a.count() as u64);
            vertices = vertices.saturating_add(n);
            let i = primitive.indices().map_or(n, |a| a.count() as u64);
            indices = indices.saturating_add(i);
        }
    }
    let triangles = indices / 3;
    let needed = file_len
        .saturating_add(buffers)
        .saturating_add(indices.saturating_mul(8))
        .saturating_add(limits::mesh_bytes(vertices, triangles));
    limits::check(path, limits, needed, || {
        let drawn = match instances.len() {
            1 => "1 instance".to_string(),
            n => format!("{n} instances"),
        };
        format!(
            "loading {vertices} vertices and {triangles} triangles ({drawn}) from {buffers} \
             bytes of buffers"
        )
    })
}

/// Reads every buffer (GLB `BIN` chunk, data URI or file relative to `path`).
fn load_buffers(
    document: &Document,
    mut blob: Option<Vec<u8>>,
    path: &Path,
) -> Result<Vec<Data>, IoError> {
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let source = match buffer.source() {
            Source::Uri(uri) if uri.starts_with("data:") => "embedded data URI".to_string(),
            Source::Uri(uri) => uri.to_string(),
            Source::Bin => "GLB BIN chunk".to_string(),
        };
        let data = Data::from_source_and_blob(buffer.source(), Some(base), &mut blob)
            .map_err(|e| buffer_error(path, buffer.index(), &source, e))?;
        if data.len() < buffer.length() {
            return Err(decode_error(
                path,
                format!(
                    "buffer {} ({source}) has {} bytes, the file declares {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// A buffer that cannot be read: a missing file is the file system's fault (named in the
/// message), anything else a decode error.
fn buffer_error(path: &Path, index: usize, source: &str, e: ::gltf::Error) -> IoError {
    match e {
        ::gltf::Error::Io(error) => IoError::Io {
            path: path.to_path_buf(),
            op: "read a buffer it references",
            error: std::io::Error::new(error.kind(), format!("{source}: {error}")),
        },
        other => decode_error(path, format!("buffer {index} ({source}): {other}")),
    }
}

/// The meshes the scene draws, each with its node's world matrix.
fn mesh_instances<'a>(
    document: &'a Document,
    path: &Path,
) -> Result<Vec<(::gltf::Mesh<'a>, Mat4)>, IoError> {
    let Some(scene) = document
        .default_scene()
        .or_else(|| document.scenes().next())
    else {
        return Ok(document.meshes().map(|m| (m, Mat4::IDENTITY)).collect());
    };
    let mut instances = Vec::new();
    let mut stack: Vec<(::gltf::Node, Mat4, usize)> =
        scene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > MAX_NODE_DEPTH {
            let message = format!("node hierarchy deeper than {MAX_NODE_DEPTH} (a cycle?)");
            return Err(decode_error(path, message));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            if instances.len() == MAX_INSTANCES {
                let message = format!("more than {MAX_INSTANCES} mesh instances");
                return Err(decode_error(path, message));
            }
            instances.push((mesh, world));
        }
        stack.extend(node.children().map(|c| (c, world, depth + 1)));
    }
    // The stack visits nodes in reverse; keep the file's order for stable vertex numbering.
    instances.reverse();
    Ok(instances)
}

/// All primitives' vertex arrays, concatenated, with how many vertices had each attribute.
#[derive(Default)]
struct GltfParts {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    tangents: Vec<[f32; 4]>,
    with_normals: usize,
    with_uvs: usize,
    with_tangents: usize,
    triangles: Vec<[u32; 3]>,
}

impl GltfParts {
    fn append(
        &mut self,
        mesh_index: usize,
        primitive: &Primitive,
        world: Mat4,
        buffers: &[Data],
        path: &Path,
    ) -> Result<(), IoError> {
        let at = format!("mesh {mesh_index} primitive {}", primitive.index());
        if primitive.mode() != Mode::Triangles {
            let mode = primitive.mode();
            return Err(unsupported_error(
                path,
                format!("{at} has mode {mode:?}; only TRIANGLES is read"),
            ));
        }
        let linear = Mat3::from_mat4(world);
        let det = linear.determinant();
        if !(det.is_normal() && det.is_finite()) {
            return Ok(()); // scale 0 (or broken) transform: nothing visible
        }
        let v = VertexData::read(primitive, buffers, path, &at)?;
        let offset = self.positions.len();
        let n = v.positions.len();
        let total =
            u32::try_from(offset + n).map_err(|_| decode_error(path, "more than 2^32 vertices"))?;
        let triangles = read_triangles(primitive, buffers, n, path, &at)?;

        let normal_matrix = linear.inverse().transpose();
        self.positions.extend(
            v.positions
                .iter()
                .map(|p| world.transform_point3(Vec3::from(*p)).to_array()),
        );
        extend_or_pad(
            &mut self.normals,
            &mut self.with_normals,
            v.normals,
            n,
            |m| {
                (normal_matrix * Vec3::from(m))
                    .normalize_or_zero()
                    .to_array()
            },
        );
        extend_or_pad(&mut self.uvs, &mut self.with_uvs, v.uvs, n, |uv| uv);
        extend_or_pad(
            &mut self.tangents,
            &mut self.with_tangents,
            v.tangents,
            n,
            |t| {
                let xyz = (linear * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
                [xyz.x, xyz.y, xyz.z, t[3] * det.signum()]
            },
        );
        let base = offset as u32;
        self.triangles
            .extend(triangles.into_iter().map(|[a, b, c]| {
                let t = if det < 0.0 { [a, c, b] } else { [a, b, c] };
                t.map(|i| i + base)
            }));
        debug_assert_eq!(self.positions.len(), total as usize);
        Ok(())
    }

    fn into_raw(self, name: String) -> RawMesh {
        let n = self.positions.len();
        let complete = |count: usize| n > 0 && count == n;
        RawMesh {
            name,
            normals: complete(self.with_normals).then_some(self.normals),
            uvs: complete(self.with_uvs).then_some(self.uvs),
            partial_uvs: (self.with_uvs > 0 && self.with_uvs < n).then_some(self.with_uvs),
            tangents: complete(self.with_tangents).then_some(self.tangents),
            positions: self.positions,
            triangles: self.triangles,
            dropped_polygons: 0,
        }
    }
}

/// Appends `values` mapped by `f`, or `n` zeros when the primitive lacks the attribute; counts
/// the vertices that had it.
fn extend_or_pad<T: Copy + Default, U>(
    out: &mut Vec<T>,
    count: &mut usize,
    values: Option<Vec<U>>,
    n: usize,
    f: impl Fn(U) -> T,
) {
    match values {
        Some(v) => {
            *count += n;
            out.extend(v.into_iter().map(f));
        }
        None => out.resize(out.len() + n, T::default()),
    }
}

/// The attributes of one primitive, in its own vertex numbering.
struct VertexData {
    positions: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    uvs: Option<Vec<[f32; 2]>>,
    tangents: Option<Vec<[f32; 4]>>,
}

impl VertexData {
    fn read(
        primitive: &Primitive,
        buffers: &[Data],
        path: &Path,
        at: &str,
    ) -> Result<Self, IoError> {
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let Some(position) = primitive.get(&Semantic::Positions) else {
            return Err(decode_error(
                path,
                format!("{at} has no POSITION attribute"),
            ));
        };
        let n = position.count();
        check_accessor(
            &position,
            &[(DataType::F32, Dimensions::Vec3)],
            "POSITION",
            path,
            at,
        )?;
        let positions = read_all(reader.read_positions(), n, "POSITION", path, at)?;

        let normals = match primitive.get(&Semantic::Normals) {
            None => None,
            Some(a) => {
                check_attribute(
                    &a,
                    n,
                    &[(DataType::F32, Dimensions::Vec3)],
                    "NORMAL",
                    path,
                    at,
                )?;
                Some(read_all(reader.read_normals(), n, "NORMAL", path, at)?)
            }
        };
        let tangents = match primitive.get(&Semantic::Tangents) {
            None => None,
            Some(a) => {
                check_attribute(
                    &a,
                    n,
                    &[(DataType::F32, Dimensions::Vec4)],
                    "TANGENT",
                    path,
                    at,
                )?;
                Some(read_all(reader.read_tangents(), n, "TANGENT", path, at)?)
            }
        };
        let material = primitive.material();
        let normal_texture = material.normal_texture();
        let transform = match &normal_texture {
            Some(t) => UvTransform::of(t.extension_value(TEXTURE_TRANSFORM))
                .map_err(|m| decode_error(path, format!("{at}: normalTexture: {m}")))?,
            None => UvTransform::IDENTITY,
        };
        let (set, transform) = transform.reading(normal_texture.map_or(0, |t| t.tex_coord()));
        let uvs = match primitive.get(&Semantic::TexCoords(set)) {
            None => None,
            Some(a) => {
                let name = format!("TEXCOORD_{set}");
                let types = [
                    (DataType::F32, Dimensions::Vec2),
                    (DataType::U8, Dimensions::Vec2),
                    (DataType::U16, Dimensions::Vec2),
                ];
                check_attribute(&a, n, &types, &name, path, at)?;
                let read = reader.read_tex_coords(set).map(|t| t.into_f32());
                let uvs = read_all(read, n, &name, path, at)?;
                Some(uvs.into_iter().map(|uv| transform.apply(uv)).collect())
            }
        };
        Ok(VertexData {
            positions,
            normals,
            uvs,
            tangents,
        })
    }
}

/// Triangles of one primitive in its own vertex numbering, checked against its `n` vertices.
fn read_triangles(
    primitive: &Primitive,
    buffers: &[Data],
    n: usize,
    path: &Path,
    at: &str,
) -> Result<Vec<[u32; 3]>, IoError> {
    let indices: Vec<u32> = match primitive.indices() {
        None => (0..n as u32).collect(),
        Some(a) => {
            let types = [
                (DataType::U8, Dimensions::Scalar),
                (DataType::U16, Dimensions::Scalar),
                (DataType::U32, Dimensions::Scalar),
            ];
            check_accessor(&a, &types, "indices", path, at)?;
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let read = reader.read_indices().map(|i| i.into_u32());
            read_all(read, a.count(), "indices", path, at)?
        }
    };
    if !indices.len().is_multiple_of(3) {
        let message = format!("{at}: {} indices is not a multiple of 3", indices.len());
        return Err(decode_error(path, message));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        let message = format!("{at}: index {bad} out of range ({n} vertices)");
        return Err(decode_error(path, message));
    }
    Ok(indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect())
}

/// An attribute accessor of an allowed type, with one element per vertex.
fn check_attribute(
    accessor: &Accessor,
    n: usize,
    types: &[(DataType, Dimensions)],
    name: &str,
    path: &Path,
    at: &str,
) -> Result<(), IoError> {
    check_accessor(accessor, types, name, path, at)?;
    if accessor.count() != n {
        let message = format!(
            "{at}: {name} has {} elements for {n} vertices",
            accessor.count()
        );
        return Err(decode_error(path, message));
    }
    Ok(())
}

/// Refuses what would make the `gltf` reader panic or misread: wrong component type or
/// dimensions, zero counts, strides shorter than an element.
fn check_accessor(
    accessor: &Accessor,
    types: &[(DataType, Dimensions)],
    name: &str,
    path: &Path,
    at: &str,
) -> Result<(), IoError> {
    let found = (accessor.data_type(), accessor.dimensions());
    if !types.contains(&found) {
        let message = format!(
            "{at}: {name} accessor of type {:?} {:?} is not supported",
            found.0, found.1
        );
        return Err(unsupported_error(path, message));
    }
    let empty_sparse = accessor.sparse().is_some_and(|s| s.count() == 0);
    if accessor.count() == 0 || empty_sparse {
        return Err(decode_error(
            path,
            format!("{at}: {name} accessor has no elements"),
        ));
    }
    let short_stride = accessor
        .view()
        .and_then(|v| v.stride())
        .is_some_and(|s| s < accessor.size());
    if short_stride {
        return Err(decode_error(
            path,
            format!("{at}: {name} byte stride is shorter than an element"),
        ));
    }
    check_bounds(accessor, name, path, at)
}

/// Refuses an accessor whose elements do not all lie within its buffer view, or a view that
/// does not lie within its buffer (also a sparse accessor's indices and values), so that no
/// count is trusted that the buffers cannot back. `accessor.count() ≥ 1` (checked before).
fn check_bounds(accessor: &Accessor, name: &str, path: &Path, at: &str) -> Result<(), IoError> {
    let size = accessor.size() as u64;
    // `count` elements of `element` bytes, `stride` apart, from `offset` of `view`.
    let fits =
        |view: &::gltf::buffer::View, offset: usize, count: usize, element: u64, what: &str| {
            let stride = view.stride().map_or(element, |s| s as u64);
            let end = (count as u64 - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(offset as u64))
                .and_then(|x| x.checked_add(element));
            let length = view.length() as u64;
            if end.is_none_or(|end| end > length) {
                let needs = end.map_or("more than 2^64".to_string(), |e| e.to_string());
                let message = format!(
                    "{at}: {name} {what} declares {count} elements ({needs} bytes of its buffer \
                 view) but the view has {length} bytes"
                );
                return Err(decode_error(path, message));
            }
            let view_end = (view.offset() as u64).checked_add(length);
            let buffer = view.buffer().length() as u64;
            if view_end.is_none_or(|e| e > buffer) {
                let message = format!(
                    "{at}: {name} buffer view {} runs past its buffer ({buffer} bytes)",
                    view.index()
                );
                return Err(decode_error(path, message));
            }
            Ok(())
        };
    if let Some(view) = accessor.view() {
        fits(&view, accessor.offset(), accessor.count(), size, "accessor")?;
    }
    if let Some(sparse) = accessor.sparse() {
        if sparse.count() > accessor.count() {
            let message = format!(
                "{at}: {name} has {} sparse values for {} elements",
                sparse.count(),
                accessor.count()
            );
            return Err(decode_error(path, message));
        }
        let indices = sparse.indices();
        let index_size = indices.index_type().size() as u64;
        fits(
            &indices.view(),
            indices.offset(),
            sparse.count(),
            index_size,
            "sparse indices",
        )?;
        let values = sparse.values();
        fits(
            &values.view(),
            values.offset(),
            sparse.count(),
            size,
            "sparse values",
        )?;
    }
    Ok(())
}

/// Collects an accessor's elements, refusing data that is missing or lies outside its buffer.
fn read_all<T>(
    iter: Option<impl Iterator<Item = T>>,
    count: usize,
    name: &str,
    path: &Path,
    at: &str,
) -> Result<Vec<T>, IoError> {
    let values: Vec<T> = iter.map(|i| i.collect()).unwrap_or_default();
    if values.len() != count {
        let message = format!("{at}: {name} data missing or outside its buffer");
        return Err(decode_error(path, message));
    }
    Ok(values)
}

/// What the renderers take from a glTF material: its normal texture (with its scale), its
/// roughness, and its base colour and metallic (glTF's metal/rough model).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshMaterial {
    /// The normal texture's file.
    pub normal: PathBuf,
    /// `normalTexture.scale` (default 1): the sampled normal's x and y are multiplied by it,
    /// then renormalized (glTF 2.0 §3.9.3; `mipfit_io::scaled_normal`).
    pub normal_scale: f32,
    /// `pbrMetallicRoughness.metallicRoughnessTexture`'s file (perceptual roughness in G), when
    /// it has one given by URI.
    pub metallic_roughness: Option<PathBuf>,
    /// `pbrMetallicRoughness.roughnessFactor` (default 1): multiplies the texture's G, or is
    /// the roughness itself without a texture.
    pub roughness_factor: f32,
    /// `pbrMetallicRoughness.baseColorTexture`'s file (sRGB-encoded RGB), when it has one
    /// given by URI.
    pub base_color: Option<PathBuf>,
    /// `pbrMetallicRoughness.baseColorFactor` (linear RGBA, default 1, 1, 1, 1): multiplies the
    /// decoded texture, or is the base colour itself without one.
    pub base_color_factor: [f32; 4],
    /// `pbrMetallicRoughness.metallicFactor` (default 1): multiplies B of
    /// `metallicRoughnessTexture`, or is the metallic value itself without one.
    pub metallic_factor: f32,
    /// The material's textures that exist but are not files (embedded in a buffer or a
    /// `data:` URI), by their glTF names (`baseColorTexture`, `metallicRoughnessTexture`): they
    /// are not read, and their factors stand alone.
    pub embedded: Vec<&'static str>,
    /// The material's textures whose UVs differ from the normal texture's (another `texCoord`
    /// or `KHR_texture_transform`), by their glTF names: the renderers read every texture at
    /// the normal texture's UVs, so these are read there too.
    pub other_uvs: Vec<&'static str>,
}

/// The first material of the glTF file that has a normal texture given by URI (embedded or
/// data-URI images give `None`), with its scale, roughness, base colour and metallic.
///
/// Used to check that a parameter chain has the size the mesh's material expects, and to fit
/// the material's own normal map and roughness when no other is given.
///
/// # Errors
/// As the loader: [`IoError::Io`] for an unreadable file, [`IoError::Decode`] for invalid
/// JSON/GLB.
pub fn material(path: &Path) -> Result<Option<MeshMaterial>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::Io {
        path: path.to_path_buf(),
        op: "read",
        error: e,
    })?;
    let (document, _) = parse_document(&bytes, path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let file = |texture: ::gltf::Texture| match texture.source().source() {
        ::gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
            Some(dir.join(percent_decode(uri)))
        }
        _ => None,
    };
    for m in document.materials() {
        let Some(normal) = m.normal_texture() else {
            continue;
        };
        let normal_scale = normal.scale();
        // Where each texture is read: its set and its transform (malformed: the identity here;
        // the mesh loader reports it).
        let normal_uvs = UvTransform::of(normal.extension_value(TEXTURE_TRANSFORM))
            .unwrap_or(UvTransform::IDENTITY)
            .reading(normal.tex_coord());
        let Some(normal) = file(normal.texture()) else {
            return Ok(None);
        };
        let pbr = m.pbr_metallic_roughness();
        let mut embedded = Vec::new();
        let mut other_uvs = Vec::new();
        let mut read = |info: Option<::gltf::texture::Info>, name: &'static str| {
            let info = info?;
            let uvs = info
                .texture_transform()
                .map_or(UvTransform::IDENTITY, UvTransform::of_info)
                .reading(info.tex_coord());
            if uvs != normal_uvs {
                other_uvs.push(name);
            }
            let path = file(info.texture());
            if path.is_none() {
                embedded.push(name);
            }
            path
        };
        let metallic_roughness = read(pbr.metallic_roughness_texture(), "metallicRoughnessTexture");
        let base_color = read(pbr.base_color_texture(), "baseColorTexture");
        return Ok(Some(MeshMaterial {
            normal,
            normal_scale,
            metallic_roughness,
            roughness_factor: pbr.roughness_factor(),
            base_color,
            base_color_factor: pbr.base_color_factor(),
            metallic_factor: pbr.metallic_factor(),
            embedded,
            other_uvs,
        }));
    }
    Ok(None)
}

/// The normal texture the glTF file's materials use, as a file path ([`material`]'s).
///
/// # Errors
/// As [`material`].
pub fn normal_texture(path: &Path) -> Result<Option<PathBuf>, IoError> {
    Ok(material(path)?.map(|m| m.normal))
}

/// Decodes `%XX` escapes of a URI path (glTF URIs are URI-encoded; `%20` → space). A `%` not
/// followed by two hex digits is kept as it is.
pub fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            // On bytes: `uri[i + 1..i + 3]` would panic inside a multibyte character.
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("");
            if let Ok(v) = u8::from_str_radix(hex, 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
