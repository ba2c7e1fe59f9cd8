//! The flags that describe a scene (mesh, material, camera, lights), shared by `render`,
//! `compare` and `view`, and the JSON scene file that can set any of them. They only build the
//! library's descriptions ([`mipfit_render::setup::SceneSetup`], [`View`], [`RenderOptions`]);
//! assembling the scene is the library's.
//!
//! A scene file (`--scene FILE.json`) is an object whose keys are these flags' long names
//! (`"mesh"`, `"distance"`, `"light"`, …; `-` or `_` alike): each key becomes the flag, placed
//! before the command line's own flags, so the command line wins. Values: strings and numbers
//! as written, `true` for a switch (`false` omits it), arrays of numbers joined with `,`
//! (`"light": [0.3, 0.4, 1]`), `"size": [512, 256]` as `512x256`, and an array of arrays
//! repeats the flag (`"light": [[1, 1, 1], [-1, 0, 1]]`).

use crate::args::named;
use crate::exit::{require_positive, Fail};
use crate::material::MaterialArgs;
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_core::aniso::LobeShape;
use mipfit_core::distant::DEFAULT_TOLERANCE;
use mipfit_core::{Brdf, FitOptions, LobeMap, Named, ParamChain};
use mipfit_io::{MapSize, NormalReadOptions};
use mipfit_mesh::{builtin_mesh, MeshLimits, UvProjection, BUILTIN_MESHES};
use mipfit_render::level::LevelRule;
use mipfit_render::render::{Mode, RenderOptions};
use mipfit_render::setup::{LoadedScene, MaterialSource, MeshSource, SceneSetup, View};
use mipfit_render::shading::{default_ks, Surface, DEFAULT_KD, DEFAULT_KS};
use mipfit_render::texture::Filter;
use std::path::{Path, PathBuf};

/// Scene flags.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// JSON scene file whose keys set these flags (the command line wins).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Built-in mesh (plane, floor, sphere, torus, bunny, spot) or an OBJ, glTF (.gltf/.glb) or
    /// PLY file.
    #[arg(long, value_name = "NAME|FILE", default_value = "bunny")]
    pub mesh: String,
    /// Generate texture coordinates for a mesh that has none.
    #[arg(long, value_parser = named::<UvProjection>())]
    pub uv: Option<UvProjection>,
    /// Parameter chain written by `mipfit fit`.
    #[arg(long, value_name = "FILE", conflicts_with = "normal")]
    pub chain: Option<PathBuf>,
    /// Normal map, fitted on the fly with the `fit` defaults.
    #[arg(long, value_name = "FILE")]
    pub normal: Option<PathBuf>,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// Lobe model of a map fitted on the fly (--normal, or a glTF mesh's own normal texture;
    /// default blinn-phong). With --chain it may only restate the chain's own (`mipfit.brdf`),
    /// which is what both renderers shade: GGX chains with Cook–Torrance (SPEC §7).
    #[arg(long, value_parser = named::<Brdf>())]
    pub brdf: Option<Brdf>,
    /// Lobe shape of a map fitted on the fly, as `fit --lobe`: `aniso` also fits the
    /// anisotropic GGX lobe of KHR_materials_anisotropy per texel (needs --brdf ggx). A chain
    /// brings its own: its `NAME.aniso.ktx2` companion, read when present.
    #[arg(long, value_parser = named::<LobeShape>(), default_value = "iso")]
    pub lobe: LobeShape,
    /// Camera distance from the mesh centre, in bounding-sphere radii (> 1).
    #[arg(
        long,
        value_name = "D",
        default_value_t = 3.0,
        allow_negative_numbers = true
    )]
    pub distance: f32,
    /// Image size.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Vertical field of view, degrees.
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 40.0,
        allow_negative_numbers = true
    )]
    pub fov: f32,
    /// Orbit the camera about the mesh centre: yaw (about +Y, towards +X) and pitch (up),
    /// degrees; 0,0 looks along −Z.
    #[arg(long, value_name = "YAW,PITCH", default_value = "0,0", value_parser = parse_vec2, allow_negative_numbers = true)]
    pub orbit: [f32; 2],
    /// Direction towards a directional light, view space (repeat for more lights; default
    /// 0.3,0.4,1).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_negative_numbers = true)]
    pub light: Vec<[f32; 3]>,
    /// Intensity of every light.
    #[arg(
        long,
        value_name = "E",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub light_intensity: f32,
    /// Diffuse albedo kd of eq. 5 (default 0.1; a glTF mesh's material: (1 − metallic) × its
    /// base colour's luminance, unless given).
    #[arg(long, value_name = "KD", allow_negative_numbers = true)]
    pub kd: Option<f32>,
    /// Specular scale (multiplies the chain's k): eq. 5's ks for Blinn-Phong (default 0.01),
    /// the Cook–Torrance term's scale for GGX (default 1).
    #[arg(long = "specular", value_name = "KS", allow_negative_numbers = true)]
    pub specular: Option<f32>,
    /// Image shift in pixels (sub-pixel motion for sequences).
    #[arg(long, value_name = "DX,DY", default_value = "0,0", value_parser = parse_vec2, allow_negative_numbers = true)]
    pub pan: [f32; 2],
    /// Sub-samples per pixel of the reference (a perfect square).
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub spp: u32,
    /// Anisotropic filtering with up to N samples (1 = trilinear).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub aniso: u32,
    /// Override the material's distant level D.
    #[arg(long, value_name = "L")]
    pub distant_level: Option<u32>,
    /// Tolerance of the distant level (relative varying specular error).
    #[arg(long, value_name = "T", default_value_t = DEFAULT_TOLERANCE)]
    pub distant_tolerance: f64,
    /// Render on the GPU (wgpu: Vulkan, e.g. lavapipe) instead of the CPU; same outputs.
    #[arg(long)]
    pub gpu: bool,
    /// Shade every triangle in texture space (no back-face or off-screen culling).
    #[arg(long)]
    pub no_cull: bool,
    /// How tsl picks its level m.
    #[arg(long, value_parser = named::<LevelRule>(), default_value = "texel-feedback")]
    pub level_rule: LevelRule,
}

/// `WxH` → `(w, h)`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("size must be in 1..=16384 on each axis, got {s:?}"));
    }
    Ok((w, h))
}

fn parse_floats<const N: usize>(s: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != N {
        return Err(format!("expected {N} comma-separated numbers, got {s:?}"));
    }
    let mut out = [0.0f32; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .trim()
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("not a finite number: {p:?}"))?;
    }
    Ok(out)
}

/// `X,Y,Z` → `[x, y, z]`.
pub fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    parse_floats::<3>(s)
}

/// `X,Y` → `[x, y]`.
pub fn parse_vec2(s: &str) -> Result<[f32; 2], String> {
    parse_floats::<2>(s)
}

impl SceneArgs {
    /// Checks the numeric flags (usage errors).
    pub fn check(&self) -> Result<(), Fail> {
        if !(self.distance.is_finite() && self.distance > 1.0) {
            return Err(Fail::Usage(format!(
                "--distance must be > 1 bounding-sphere radius, else the camera is inside the object (got {})",
                self.distance
            )));
        }
        if !(self.fov.is_finite() && self.fov > 0.0 && self.fov < 170.0) {
            return Err(Fail::Usage(format!(
                "--fov must be in (0, 170) degrees (got {})",
                self.fov
            )));
        }
        require_positive("--light-intensity", self.light_intensity)?;
        if let Some(kd) = self.kd.filter(|kd| !(kd.is_finite() && *kd >= 0.0)) {
            return Err(Fail::Usage(format!(
                "--kd must be a finite number ≥ 0 (got {kd})"
            )));
        }
        if let Some(ks) = self.specular {
            require_positive("--specular", ks)?;
        }
        for l in &self.light {
            if l.iter().all(|&c| c == 0.0) {
                return Err(Fail::Usage("--light must not be the zero vector".into()));
            }
        }
        if self.aniso == 0 || self.aniso > Filter::MAX_ANISO {
            return Err(Fail::Usage(format!(
                "--aniso must be in 1..={} (got {})",
                Filter::MAX_ANISO,
                self.aniso
            )));
        }
        require_positive("--distant-tolerance", self.distant_tolerance)?;
        if self.lobe == LobeShape::Aniso {
            if self.chain.is_some() {
                return Err(Fail::Usage(
                    "--lobe aniso applies to maps fitted on the fly: a --chain brings its own anisotropy (its NAME.aniso.ktx2 companion)".into(),
                ));
            }
            if self.brdf != Some(Brdf::Ggx) {
                return Err(Fail::Usage(
                    "--lobe aniso is a fitted GGX lobe: use --brdf ggx".into(),
                ));
            }
        }
        let n = (self.spp as f64).sqrt().round() as u32;
        if self.spp == 0 || n * n != self.spp {
            return Err(Fail::Usage(format!(
                "--spp must be a perfect square (1, 4, 16, 64, 256, …), got {}",
                self.spp
            )));
        }
        self.material.check()
    }

    /// The scene these flags describe. Without `--chain` or `--normal`, a glTF mesh's own
    /// normal texture is the material.
    pub fn setup(&self) -> Result<SceneSetup, Fail> {
        let mesh = MeshSource::named(&self.mesh, self.uv);
        if let MeshSource::File { path, .. } = &mesh {
            if path.extension().is_none() && !path.exists() {
                return Err(Fail::Usage(format!(
                    "--mesh {}: not a built-in mesh ({}) nor a file",
                    self.mesh,
                    BUILTIN_MESHES.join(", ")
                )));
            }
        }
        let material = if let Some(chain) = &self.chain {
            MaterialSource::Chain(chain.clone())
        } else if let Some(normal) = &self.normal {
            MaterialSource::Fit(self.material.normal_source(normal))
        } else if let Some(own) = mesh.material()? {
            // The mesh's own material: its normal texture with its scale, and its roughness
            // unless a flag gives the powers (roughnessFactor × G of metallicRoughnessTexture,
            // resampled to the normal texture's size where it differs, as `mipfit gltf` does;
            // or the factor). A map given by a flag must have the normal texture's size.
            let (power, map_size) = if self.material.names_power() {
                (self.material.power_source(), MapSize::Exact)
            } else {
                let power = match own.metallic_roughness {
                    Some(path) => mipfit_io::PowerSource::RoughnessMap {
                        path,
                        channel: mipfit_io::MapChannel::G,
                        factor: own.roughness_factor,
                    },
                    None => mipfit_io::PowerSource::Constant(crate::material::roughness_power(
                        own.roughness_factor,
                    )),
                };
                (power, MapSize::Resample)
            };
            MaterialSource::MeshTexture {
                read: NormalReadOptions {
                    scale: own.normal_scale,
                    ..self.material.normal_options()
                },
                power,
                ks: self.material.ks(),
                map_size,
            }
        } else {
            return Err(Fail::Usage(
                "give the material: --chain FILE.ktx2 or --normal FILE".into(),
            ));
        };
        Ok(SceneSetup {
            mesh,
            material,
            lights_view: self.light.clone(),
            light_intensity: self.light_intensity,
            orbit: self.orbit,
            surface: Surface {
                kd: self.kd.unwrap_or(DEFAULT_KD),
                ks: self.specular.unwrap_or(DEFAULT_KS),
                ..Surface::default()
            },
            explicit_kd: self.kd.is_some(),
            distant_tolerance: self.distant_tolerance,
            mesh_limits: MeshLimits {
                max_bytes: u64::MAX,
            },
        })
    }

    /// The input files (for the output-is-an-input check).
    pub fn input_paths(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self
            .material
            .map_paths()
            .into_iter()
            .map(Path::to_path_buf)
            .collect();
        v.extend(self.chain.clone());
        v.extend(self.normal.clone());
        v.extend(self.scene.clone());
        if builtin_mesh(&self.mesh).is_none() {
            v.push(PathBuf::from(&self.mesh));
        }
        v
    }

    /// Loads the scene (fitting a normal map with the `fit` defaults, with a progress bar),
    /// refusing inputs beyond the memory budget before reading them.
    pub fn load_scene(&self, ctx: &Context) -> Result<LoadedScene, Fail> {
        let mut setup = self.setup()?;
        setup.mesh_limits = MeshLimits {
            max_bytes: ctx.max_memory,
        };
        check_scene_memory(&setup, ctx)?;
        let quiet = ctx.quiet;
        let fit_options = self.fit_options();
        let lobe = self.lobe;
        let mut fit = |level0: LobeMap, normal: &Path| -> ParamChain {
            note(
                quiet,
                &format!(
                    "fitting {} ({}x{})…",
                    normal.display(),
                    level0.width,
                    level0.height
                ),
            );
            let (chain, _, _, secs) =
                crate::cmd_fit::fit_with_progress(level0, &fit_options, lobe, quiet);
            note(quiet, &format!("fitted in {secs:.1} s"));
            chain
        };
        let mut loaded = setup.load(&mut fit)?;
        if self.specular.is_none() {
            loaded.scene.surface.ks = default_ks(loaded.scene.material.brdf);
        }
        if let MaterialSource::Chain(path) = &setup.material {
            self.material.check_against_chain(path, &loaded.chain)?;
            check_brdf_against_chain(self.brdf, path, &loaded.chain)?;
        }
        for w in &loaded.warnings {
            note(quiet, &format!("mipfit: warning: {w}"));
        }
        Ok(loaded)
    }

    /// How a map fitted on the fly is fitted: the `fit` defaults with `--brdf`.
    pub fn fit_options(&self) -> FitOptions {
        FitOptions {
            brdf: self.brdf.unwrap_or_default(),
            ..FitOptions::default()
        }
    }

    /// Where the camera is.
    pub fn view(&self, distance: f32) -> View {
        View {
            distance,
            size: self.size,
            fov_y_deg: self.fov,
            orbit: self.orbit,
            pan: self.pan,
        }
    }

    pub fn options(&self, mode: Mode) -> RenderOptions {
        RenderOptions {
            mode,
            spp: self.spp,
            filter: Filter::from_aniso(self.aniso),
            cull: !self.no_cull,
            distant_override: self.distant_level,
            level_rule: self.level_rule,
        }
    }
}

/// Refuses a `--brdf` that is not the chain's own lobe model (`mipfit.brdf`), naming both.
pub fn check_brdf_against_chain(
    brdf: Option<Brdf>,
    path: &Path,
    chain: &ParamChain,
) -> Result<(), Fail> {
    match brdf {
        Some(b) if b != chain.info.brdf => Err(Fail::Usage(format!(
            "--brdf {} contradicts {}, which records brdf {}",
            b.name(),
            path.display(),
            chain.info.brdf.name()
        ))),
        _ => Ok(()),
    }
}

/// Bytes the renderers need per texel of a material's level 0, beside decoding it: the fitted
/// and linear lobe chains (`[nx, ny, nz, k, v, d_x, d_y, s]`, 32 B per texel over all levels
/// each, `mipfit_render::texture::LobeChain`) and the lit texture with its chain and coverage
/// (about 12 B).
const RENDER_BYTES_PER_TEXEL: u64 = 2 * 43 + 12;

/// Refuses a scene whose material would need more than the budget, from the headers alone.
pub fn check_scene_memory(setup: &SceneSetup, ctx: &Context) -> Result<(), Fail> {
    let (path, texels, decode) = match &setup.material {
        MaterialSource::Chain(p) => {
            let h = mipfit_io::probe_ktx2(p)?;
            (p.clone(), h.texels(), h.read_chain_bytes())
        }
        MaterialSource::Fit(n) => {
            let h = mipfit_io::probe_image(&n.path)?;
            let texels = h.width as u64 * h.height as u64;
            let fit = crate::material::fit_bytes(h.width, h.height);
            (n.path.clone(), texels, h.normal_map_bytes() + fit)
        }
        MaterialSource::MeshTexture { power, .. } => {
            let Some(tex) = setup.mesh.normal_texture()? else {
                return Ok(());
            };
            let h = mipfit_io::probe_image(&tex)?;
            let texels = h.width as u64 * h.height as u64;
            let fit = crate::material::fit_bytes(h.width, h.height);
            let map = match power {
                mipfit_io::PowerSource::Constant(_) => 0,
                mipfit_io::PowerSource::PowerMap { path, .. }
                | mipfit_io::PowerSource::RoughnessMap { path, .. }
                | mipfit_io::PowerSource::GlossMap { path, .. } => {
                    let m = mipfit_io::probe_image(path)?;
                    // Resampled: the f64 rows between the two passes and the f32 result.
                    let resampled = if (m.width, m.height) == (h.width, h.height) {
                        0
                    } else {
                        m.height as u64 * h.width as u64 * 8 + texels * 4
                    };
                    m.scalar_map_bytes() + resampled
                }
            };
            (tex, texels, h.normal_map_bytes() + fit + map)
        }
    };
    let mut needed = decode + texels * RENDER_BYTES_PER_TEXEL;
    // A glTF material's appearance: its chain ([Y, metallic], 8 B per texel over all levels,
    // 11 B) and the decoded base colour.
    if let Some(own) = setup.mesh.material()? {
        needed += texels * 11;
        // (A missing file is a warning when the scene loads, not a refusal here.)
        if let Some(Ok(h)) = own.base_color.as_ref().map(|b| mipfit_io::probe_image(b)) {
            needed += h.normal_map_bytes();
        }
    }
    mipfit_io::check_memory(&path, "rendering this material", needed, ctx.max_memory)?;
    Ok(())
}

/// Turns a scene file's keys into flags (module doc). Errors name the file.
pub fn scene_file_flags(path: &Path) -> Result<Vec<String>, Fail> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Fail::Io(format!("{}: cannot read: {e}", path.display())))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Fail::Invalid(format!("{}: not valid JSON: {e}", path.display())))?;
    let obj = value.as_object().ok_or_else(|| {
        Fail::Invalid(format!(
            "{}: a scene file must be a JSON object",
            path.display()
        ))
    })?;
    let mut flags = Vec::new();
    for (key, v) in obj {
        let flag = format!("--{}", key.replace('_', "-"));
        if key == "scene" {
            return Err(Fail::Invalid(format!(
                "{}: a scene file cannot name another scene",
                path.display()
            )));
        }
        let bad = || {
            Fail::Invalid(format!(
                "{}: key {key:?}: unsupported value {v}",
                path.display()
            ))
        };
        match v {
            serde_json::Value::Bool(true) => flags.push(flag),
            serde_json::Value::Bool(false) | serde_json::Value::Null => {}
            // `--flag=value`: a value such as `-1,0,0.5` must not read as a flag.
            serde_json::Value::String(s) => flags.push(format!("{flag}={s}")),
            serde_json::Value::Number(n) => flags.push(format!("{flag}={n}")),
            serde_json::Value::Array(items) if items.iter().all(|i| i.is_array()) => {
                for i in items {
                    flags.push(format!("{flag}={}", join_numbers(i, key).ok_or_else(bad)?));
                }
            }
            serde_json::Value::Array(_) => {
                flags.push(format!("{flag}={}", join_numbers(v, key).ok_or_else(bad)?))
            }
            serde_json::Value::Object(_) => return Err(bad()),
        }
    }
    Ok(flags)
}

fn join_numbers(v: &serde_json::Value, key: &str) -> Option<String> {
    let items = v.as_array()?;
    let nums: Option<Vec<String>> = items
        .iter()
        .map(|i| i.as_f64().map(|x| x.to_string()))
        .collect();
    let nums = nums?;
    Some(if key == "size" {
        nums.join("x")
    } else {
        nums.join(",")
    })
}
