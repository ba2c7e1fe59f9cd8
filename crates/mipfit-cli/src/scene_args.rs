//! The flags that describe a scene (mesh, material, camera, lights), shared by `render`,
//! `compare` and `view`, and the JSON scene file that can set any of them.
//!
//! A scene file (`--scene FILE.json`) is an object whose keys are these flags' long names
//! (`"mesh"`, `"distance"`, `"light"`, …; `-` or `_` alike): each key becomes the flag, placed
//! before the command line's own flags, so the command line wins. Values: strings and numbers
//! as written, `true` for a switch (`false` omits it), arrays of numbers joined with `,`
//! (`"light": [0.3, 0.4, 1]`), `"size": [512, 256]` as `512x256`, and an array of arrays
//! repeats the flag (`"light": [[1, 1, 1], [-1, 0, 1]]`).

use crate::exit::{require_positive, Fail};
use crate::material::MaterialArgs;
use crate::progress::note;
use clap::{Args, ValueEnum};
use mipfit_mesh::{builtin_mesh, load_mesh_report, UvProjection, BUILTIN_MESHES};
use mipfit_render::camera::Camera;
use mipfit_render::level::LevelRule;
use mipfit_render::render::{Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};
use mipfit_render::texture::Filter;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum UvArg {
    Cylindrical,
    Spherical,
    Planar,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Per-pixel shading of trilinearly filtered normals and power (eq. 2; what games do).
    ScreenLinear,
    /// Per-pixel shading of the trilinearly filtered fitted chain.
    ScreenFitted,
    /// Texture-space lighting at the selected level m; screen-fitted past the distant level.
    Tsl,
    /// Texture-space lighting always at level 0.
    TslFull,
    /// Eq. 1 ground truth by stratified supersampling (--spp).
    Reference,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::ScreenLinear => Mode::ScreenLinear,
            ModeArg::ScreenFitted => Mode::ScreenFitted,
            ModeArg::Tsl => Mode::Tsl,
            ModeArg::TslFull => Mode::TslFull,
            ModeArg::Reference => Mode::Reference,
        }
    }
}

/// Scene flags.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// JSON scene file whose keys set these flags (the command line wins).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Built-in mesh (plane, sphere, torus, bunny) or an OBJ, glTF (.gltf/.glb) or PLY file.
    #[arg(long, value_name = "NAME|FILE", default_value = "bunny")]
    pub mesh: String,
    /// Generate texture coordinates for a mesh that has none.
    #[arg(long, value_enum)]
    pub uv: Option<UvArg>,
    /// Parameter chain written by `mipfit fit`.
    #[arg(long, value_name = "FILE", conflicts_with = "normal")]
    pub chain: Option<PathBuf>,
    /// Normal map, fitted on the fly with the `fit` defaults.
    #[arg(long, value_name = "FILE")]
    pub normal: Option<PathBuf>,
    #[command(flatten)]
    pub material: MaterialArgs,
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
    /// Diffuse albedo kd of eq. 5.
    #[arg(long, value_name = "KD", default_value_t = DEFAULT_KD, allow_negative_numbers = true)]
    pub kd: f32,
    /// Specular scale of eq. 5 (multiplies the chain's k).
    #[arg(long = "specular", value_name = "KS", default_value_t = DEFAULT_KS, allow_negative_numbers = true)]
    pub specular: f32,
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
    #[arg(long, value_name = "T", default_value_t = mipfit_core::distant::DEFAULT_TOLERANCE)]
    pub distant_tolerance: f64,
    /// Render on the GPU (wgpu: Vulkan, e.g. lavapipe) instead of the CPU; same outputs.
    #[arg(long)]
    pub gpu: bool,
    /// Shade every triangle in texture space (no back-face or off-screen culling).
    #[arg(long)]
    pub no_cull: bool,
    /// How tsl picks its level m: the patent's geometric bound, or feedback from the screen
    /// pass's own LODs.
    #[arg(long, value_enum, default_value_t = LevelRuleArg::Bound)]
    pub level_rule: LevelRuleArg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LevelRuleArg {
    /// Per object, from each triangle's least texel movement at its nearest depth (patent).
    Bound,
    /// The exact finest level the screen pass reads this frame (visibility first).
    Feedback,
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

/// Default key light, view space: from the upper right, in front.
pub const DEFAULT_LIGHT: [f32; 3] = [0.3, 0.4, 1.0];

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
        if !(self.kd.is_finite() && self.kd >= 0.0) {
            return Err(Fail::Usage(format!(
                "--kd must be a finite number ≥ 0 (got {})",
                self.kd
            )));
        }
        require_positive("--specular", self.specular)?;
        for l in &self.light {
            if l.iter().all(|&c| c == 0.0) {
                return Err(Fail::Usage("--light must not be the zero vector".into()));
            }
        }
        if self.aniso == 0 || self.aniso > 16 {
            return Err(Fail::Usage(format!(
                "--aniso must be in 1..=16 (got {})",
                self.aniso
            )));
        }
        require_positive("--distant-tolerance", self.distant_tolerance)?;
        let n = (self.spp as f64).sqrt().round() as u32;
        if self.spp == 0 || n * n != self.spp {
            return Err(Fail::Usage(format!(
                "--spp must be a perfect square (1, 4, 16, 64, 256, …), got {}",
                self.spp
            )));
        }
        Ok(())
    }

    /// The input files (for the output-is-an-input check).
    pub fn input_paths(&self) -> Vec<&Path> {
        let mut v: Vec<&Path> = self.material.map_paths();
        v.extend(self.chain.as_deref());
        v.extend(self.normal.as_deref());
        v.extend(self.scene.as_deref());
        if !BUILTIN_MESHES.contains(&self.mesh.as_str()) {
            v.push(Path::new(&self.mesh));
        }
        v
    }

    /// The normal texture a glTF mesh's material names, if any.
    fn mesh_normal_texture(&self) -> Result<Option<PathBuf>, Fail> {
        let path = Path::new(&self.mesh);
        let is_gltf = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
        if !is_gltf || builtin_mesh(&self.mesh).is_some() {
            return Ok(None);
        }
        Ok(mipfit_mesh::gltf::normal_texture(path)?)
    }

    /// Loads the mesh and the material and assembles the scene. Without `--chain` or
    /// `--normal`, a glTF mesh's own normal texture is fitted; a chain whose size differs from
    /// the normal texture the mesh's material names is refused.
    pub fn load_scene(&self, quiet: bool) -> Result<Scene, Fail> {
        let mesh = self.load_mesh(quiet)?;
        let expected = self.mesh_normal_texture()?;
        let own_normal = if self.chain.is_none() && self.normal.is_none() {
            expected.clone()
        } else {
            None
        };
        let chain = if let Some(path) = &self.chain {
            mipfit_io::read_chain(path)?
        } else if let Some(normal) = self.normal.as_ref().or(own_normal.as_ref()) {
            let level0 = self.material.load(normal, quiet)?;
            note(
                quiet,
                &format!(
                    "fitting {} ({}x{})…",
                    normal.display(),
                    level0.width,
                    level0.height
                ),
            );
            let (mut chain, _, secs) = crate::cmd_fit::fit_with_progress(
                level0,
                &mipfit_core::FitOptions::default(),
                quiet,
            );
            chain.info.input_convention = self.material.convention();
            note(quiet, &format!("fitted in {secs:.1} s"));
            chain
        } else {
            return Err(Fail::Usage(
                "give the material: --chain FILE.ktx2 or --normal FILE".into(),
            ));
        };
        if let Some(tex) = &expected {
            if let Ok((w, h)) = image::image_dimensions(tex) {
                let (cw, ch) = (chain.levels[0].width, chain.levels[0].height);
                if (cw, ch) != (w, h) {
                    let what = self
                        .chain
                        .as_ref()
                        .or(self.normal.as_ref())
                        .map_or(String::from("the material"), |p| p.display().to_string());
                    return Err(Fail::Invalid(format!(
                        "{what}: the material is {cw}x{ch} but the mesh {} expects its normal texture {} at {w}x{h}",
                        self.mesh,
                        tex.display()
                    )));
                }
            }
        }
        let material = Material::new(&chain, self.distant_tolerance);
        Ok(Scene::new(
            mesh,
            material,
            self.lights_world(),
            self.surface(),
        ))
    }

    /// The mesh: a built-in name or a file.
    pub fn load_mesh(&self, quiet: bool) -> Result<mipfit_mesh::Mesh, Fail> {
        if let Some(m) = builtin_mesh(&self.mesh) {
            return Ok(m);
        }
        let path = Path::new(&self.mesh);
        if path.extension().is_none() && !path.exists() {
            return Err(Fail::Usage(format!(
                "--mesh {}: not a built-in mesh ({}) nor a file",
                self.mesh,
                BUILTIN_MESHES.join(", ")
            )));
        }
        let uv = self.uv.map(|u| match u {
            UvArg::Cylindrical => UvProjection::Cylindrical,
            UvArg::Spherical => UvProjection::Spherical,
            UvArg::Planar => UvProjection::Planar,
        });
        let (mesh, report) = load_mesh_report(path, uv)?;
        if report.dropped_degenerate > 0 {
            note(
                quiet,
                &format!(
                    "mipfit: warning: {}: dropped {} degenerate triangles",
                    path.display(),
                    report.dropped_degenerate
                ),
            );
        }
        Ok(mesh)
    }

    /// Lights in world space: `--light` is in view space, turned with the camera's orbit.
    pub fn lights_world(&self) -> Vec<Light> {
        let dirs = if self.light.is_empty() {
            vec![DEFAULT_LIGHT]
        } else {
            self.light.clone()
        };
        let cam = Camera::orbiting([0.0; 3], 1.0, 2.0, self.orbit, 1, 1);
        dirs.into_iter()
            .map(|d| Light {
                direction: cam.view_dir_to_world(glam::Vec3::from(d).normalize()),
                intensity: self.light_intensity,
            })
            .collect()
    }

    pub fn surface(&self) -> Surface {
        Surface {
            kd: self.kd,
            ks: self.specular,
        }
    }

    /// The camera at `distance` radii with this scene's size, field of view and pan.
    pub fn camera(&self, scene: &Scene, distance: f32) -> Camera {
        let (c, r) = scene.mesh.bounding_sphere();
        let mut cam = Camera::orbiting(c, r, distance, self.orbit, self.size.0, self.size.1);
        cam.fov_y_deg = self.fov;
        cam.pan = self.pan;
        cam
    }

    pub fn options(&self, mode: Mode) -> RenderOptions {
        RenderOptions {
            mode,
            spp: self.spp,
            filter: Filter::from_aniso(self.aniso),
            cull: !self.no_cull,
            distant_override: self.distant_level,
            level_rule: match self.level_rule {
                LevelRuleArg::Bound => LevelRule::Bound,
                LevelRuleArg::Feedback => LevelRule::Feedback,
            },
        }
    }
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
