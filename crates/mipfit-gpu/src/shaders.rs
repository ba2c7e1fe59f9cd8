//! The WGSL modules of the renderer, assembled from the files in `src/shaders/` by string
//! concatenation (WGSL has no `#include`). Every pass that shades (the texture-space lighting
//! pass, the screen passes, the reference) starts with the lobe file of the scene's model
//! ([`lobe_file`]), then `brdf.wgsl` (whose `shade` calls the lobe file's
//! `specular_shade`) and the model's texel file ([`texel_file`]: `shade_texel`, which
//! `shade_point` calls, with GGX's anisotropic lobes), then `mesh_vertex.wgsl` (the vertex buffer's layout) and, on screen,
//! `view.wgsl` (camera uniforms, the screen vertex shader and the LOD); `fullscreen.wgsl` is the
//! vertex stage of the full-screen passes. [`Shader::parts`] lists each module's files.
//!
//! # The lobe model seam
//!
//! The specular lobe is the one part of the shading that depends on the lobe model
//! ([`mipfit_core::Brdf`], from the material: [`mipfit_render::render::Material::brdf`]). Each
//! model has one file `shaders/lobe_<model>.wgsl` defining
//! `fn specular_lobe(scale: f32, c: f32, v: f32) -> f32` and
//! `fn specular_shade(scale, n_dot_h, n_dot_l, n_dot_v, v_dot_h, v, f0: f32) -> f32`, the exact
//! mirrors of the model's [`mipfit_core::model::LobeModel::specular_f32`] and
//! [`mipfit_core::model::LobeModel::shade_specular_f32`] (same operations in the same order;
//! Blinn-Phong's shading term is its lobe, GGX's is Cook–Torrance), and
//! [`lobe_file`] holds the one `match` from [`mipfit_core::Brdf`] to that file. A model with
//! anisotropic lobes (GGX, SPEC §7) also defines `specular_shade_aniso` there (the mirror of
//! `mipfit_core::model::ggx::shade_specular_aniso_f32`) and takes `brdf_aniso.wgsl` as its
//! texel file (`shade_aniso`, `shade_texel` of `mipfit_render::shading`); the others take
//! `brdf_iso.wgsl` ([`texel_file`]). The renderer
//! compiles its shading pipelines for the scene's model (Blinn-Phong at start-up; rebuilt when a
//! scene of another model arrives). **Adding a lobe model to the GPU is one new
//! `lobe_<model>.wgsl` and one arm in [`lobe_file`] and in [`texel_file`]**; the naga tests (`tests/shaders.rs`)
//! validate every module for every model of `Brdf::ALL`.

use mipfit_core::Brdf;

/// One assembled shader module.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shader {
    /// Texture-space lighting into the lit texture at level `m`.
    TslLighting,
    /// Jump-flood gutter fill of the lit texture.
    Gutter,
    /// One box-filtered MIP level of the lit texture.
    Mipgen,
    /// `screen-linear`, `screen-fitted` (lobe chain), the TSL screen pass (lit chain) and the
    /// feedback pre-pass.
    Screen,
    /// One sub-sample of the `reference`.
    Reference,
    /// Adds one reference sub-sample into the accumulator.
    Accumulate,
    /// The minimum λ of the feedback pre-pass.
    Feedback,
}

/// A WGSL file: `(file name, text)`.
pub type WgslFile = (&'static str, &'static str);

const LOBE_BLINN_PHONG: WgslFile = (
    "lobe_blinn_phong.wgsl",
    include_str!("shaders/lobe_blinn_phong.wgsl"),
);
const LOBE_GGX: WgslFile = ("lobe_ggx.wgsl", include_str!("shaders/lobe_ggx.wgsl"));
const BRDF: WgslFile = ("brdf.wgsl", include_str!("shaders/brdf.wgsl"));
const BRDF_ANISO: WgslFile = ("brdf_aniso.wgsl", include_str!("shaders/brdf_aniso.wgsl"));
const BRDF_ISO: WgslFile = ("brdf_iso.wgsl", include_str!("shaders/brdf_iso.wgsl"));
const VIEW: WgslFile = ("view.wgsl", include_str!("shaders/view.wgsl"));
const MESH_VERTEX: WgslFile = ("mesh_vertex.wgsl", include_str!("shaders/mesh_vertex.wgsl"));
/// `fullscreen.wgsl`: the vertex stage `vs_main` of a full-screen pass (one triangle covering
/// the target, from the vertex index alone; no vertex buffer). Public for passes outside this
/// crate (the viewer's present pass, `mipfit-view`), which prepend it to their fragment stage.
pub const FULLSCREEN: WgslFile = ("fullscreen.wgsl", include_str!("shaders/fullscreen.wgsl"));
const TSL_LIGHTING: WgslFile = (
    "tsl_lighting.wgsl",
    include_str!("shaders/tsl_lighting.wgsl"),
);
const GUTTER: WgslFile = ("gutter.wgsl", include_str!("shaders/gutter.wgsl"));
const MIPGEN: WgslFile = ("mipgen.wgsl", include_str!("shaders/mipgen.wgsl"));
const SCREEN: WgslFile = ("screen.wgsl", include_str!("shaders/screen.wgsl"));
const REFERENCE: WgslFile = ("reference.wgsl", include_str!("shaders/reference.wgsl"));
const ACCUMULATE: WgslFile = ("accumulate.wgsl", include_str!("shaders/accumulate.wgsl"));
const FEEDBACK: WgslFile = ("feedback.wgsl", include_str!("shaders/feedback.wgsl"));

/// The lobe file of `brdf`: the one place a lobe model meets the GPU (module doc). It defines
/// `fn specular_lobe(scale: f32, c: f32, v: f32) -> f32` and `fn specular_shade(…) -> f32`, the
/// WGSL twins of [`Brdf::specular_f32`] and [`Brdf::shade_specular_f32`].
pub fn lobe_file(brdf: Brdf) -> WgslFile {
    match brdf {
        Brdf::BlinnPhong => LOBE_BLINN_PHONG,
        Brdf::Ggx => LOBE_GGX,
    }
}

/// The texel file of `brdf`, which follows `brdf.wgsl`: its `shade_texel` is
/// `mipfit_render::shading::shade_texel` for the model. `brdf_aniso.wgsl` for GGX, whose lobes
/// can be anisotropic (SPEC §7: `shade_aniso` where a texel's strength is positive, calling
/// the lobe file's `specular_shade_aniso`); `brdf_iso.wgsl` (`shade` for every texel) for
/// Blinn-Phong, whose chains never carry anisotropy.
pub fn texel_file(brdf: Brdf) -> WgslFile {
    match brdf {
        Brdf::BlinnPhong => BRDF_ISO,
        Brdf::Ggx => BRDF_ANISO,
    }
}

impl Shader {
    /// Every module.
    pub const ALL: [Shader; 7] = [
        Shader::TslLighting,
        Shader::Gutter,
        Shader::Mipgen,
        Shader::Screen,
        Shader::Reference,
        Shader::Accumulate,
        Shader::Feedback,
    ];

    /// The module's name: the file of its own pass.
    pub fn name(self) -> &'static str {
        self.files()
            .last()
            .expect("every module has its own file")
            .0
    }

    /// Whether the module shades (and so depends on the lobe model: its parts start with
    /// [`lobe_file`] and `brdf.wgsl`).
    pub fn shades(self) -> bool {
        self.files().first() == Some(&BRDF)
    }

    /// The files of the module apart from the lobe file, in concatenation order.
    fn files(self) -> &'static [WgslFile] {
        match self {
            Shader::TslLighting => &[BRDF, MESH_VERTEX, TSL_LIGHTING],
            Shader::Gutter => &[GUTTER],
            Shader::Mipgen => &[MIPGEN],
            Shader::Screen => &[BRDF, MESH_VERTEX, VIEW, SCREEN],
            Shader::Reference => &[BRDF, MESH_VERTEX, VIEW, REFERENCE],
            Shader::Accumulate => &[FULLSCREEN, ACCUMULATE],
            Shader::Feedback => &[FEEDBACK],
        }
    }

    /// The files the module is made of for lobe model `brdf`, in concatenation order: when the
    /// module [`Shader::shades`], the lobe file first and the texel file ([`texel_file`])
    /// right after `brdf.wgsl` (`brdf` is not used otherwise).
    pub fn parts(self, brdf: Brdf) -> Vec<WgslFile> {
        let files = self.files();
        if !self.shades() {
            return files.to_vec();
        }
        let mut parts = vec![lobe_file(brdf), files[0], texel_file(brdf)];
        parts.extend_from_slice(&files[1..]);
        parts
    }

    /// The assembled WGSL source for lobe model `brdf`.
    pub fn source(self, brdf: Brdf) -> String {
        assemble(&self.parts(brdf))
    }
}

/// Concatenates WGSL files, each after a `// ---- name ----` line.
pub fn assemble(files: &[WgslFile]) -> String {
    let mut s = String::new();
    for (name, text) in files {
        s.push_str("// ---- ");
        s.push_str(name);
        s.push_str(" ----\n");
        s.push_str(text);
        s.push('\n');
    }
    s
}
