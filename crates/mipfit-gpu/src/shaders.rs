//! The WGSL modules of the renderer, assembled from the files in `src/shaders/` by string
//! concatenation (WGSL has no `#include`): `brdf.wgsl` (eq. 5, shared by every pass that
//! shades) and `view.wgsl` (camera uniforms and the screen vertex shader) are prepended to the
//! passes that need them.
//!
//! The test `tests/shaders.rs` parses and validates every module with naga on any machine.

/// One assembled shader module.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shader {
    /// Texture-space lighting into the lit texture at level `m`.
    TslLighting,
    /// Jump-flood gutter fill of the lit texture.
    Gutter,
    /// One box-filtered MIP level of the lit texture.
    Mipgen,
    /// `screen-linear`, `screen-fitted` (lobe chain) and the TSL screen pass (lit chain).
    Screen,
    /// One sub-sample of the `reference`.
    Reference,
    /// Adds one reference sub-sample into the accumulator.
    Accumulate,
    /// The minimum λ of the feedback pre-pass.
    Feedback,
    /// The viewer's present pass.
    Display,
}

const BRDF: (&str, &str) = ("brdf.wgsl", include_str!("shaders/brdf.wgsl"));
const VIEW: (&str, &str) = ("view.wgsl", include_str!("shaders/view.wgsl"));
const MESH_VERTEX: (&str, &str) = ("mesh_vertex.wgsl", include_str!("shaders/mesh_vertex.wgsl"));
const FULLSCREEN: (&str, &str) = ("fullscreen.wgsl", include_str!("shaders/fullscreen.wgsl"));
const TSL_LIGHTING: (&str, &str) = (
    "tsl_lighting.wgsl",
    include_str!("shaders/tsl_lighting.wgsl"),
);
const GUTTER: (&str, &str) = ("gutter.wgsl", include_str!("shaders/gutter.wgsl"));
const MIPGEN: (&str, &str) = ("mipgen.wgsl", include_str!("shaders/mipgen.wgsl"));
const SCREEN: (&str, &str) = ("screen.wgsl", include_str!("shaders/screen.wgsl"));
const REFERENCE: (&str, &str) = ("reference.wgsl", include_str!("shaders/reference.wgsl"));
const ACCUMULATE: (&str, &str) = ("accumulate.wgsl", include_str!("shaders/accumulate.wgsl"));
const FEEDBACK: (&str, &str) = ("feedback.wgsl", include_str!("shaders/feedback.wgsl"));
const DISPLAY: (&str, &str) = ("display.wgsl", include_str!("shaders/display.wgsl"));

impl Shader {
    /// Every module.
    pub const ALL: [Shader; 8] = [
        Shader::TslLighting,
        Shader::Gutter,
        Shader::Mipgen,
        Shader::Screen,
        Shader::Reference,
        Shader::Accumulate,
        Shader::Feedback,
        Shader::Display,
    ];

    /// The module's name: the file of its own pass.
    pub fn name(self) -> &'static str {
        self.parts()
            .last()
            .expect("every module has its own file")
            .0
    }

    /// The files the module is made of, `(file name, text)`, in concatenation order.
    pub fn parts(self) -> &'static [(&'static str, &'static str)] {
        match self {
            Shader::TslLighting => &[BRDF, MESH_VERTEX, TSL_LIGHTING],
            Shader::Gutter => &[GUTTER],
            Shader::Mipgen => &[MIPGEN],
            Shader::Screen => &[BRDF, MESH_VERTEX, VIEW, SCREEN],
            Shader::Reference => &[BRDF, MESH_VERTEX, VIEW, REFERENCE],
            Shader::Accumulate => &[FULLSCREEN, ACCUMULATE],
            Shader::Feedback => &[FEEDBACK],
            Shader::Display => &[FULLSCREEN, DISPLAY],
        }
    }

    /// The assembled WGSL source.
    pub fn source(self) -> String {
        let mut s = String::new();
        for (name, text) in self.parts() {
            s.push_str("// ---- ");
            s.push_str(name);
            s.push_str(" ----\n");
            s.push_str(text);
            s.push('\n');
        }
        s
    }
}
