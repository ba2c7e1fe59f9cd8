//! Mean FLIP of `tsl` (lit texture at level m) against `tsl-full` (level 0) along a dolly:
//! `cargo run --release -p mipfit-render --example tsl_vs_full -- CHAIN.ktx2 MESH`.

use mipfit_mesh::builtin_mesh;
use mipfit_render::camera::Camera;
use mipfit_render::render::{render, Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let chain = mipfit_io::read_chain(std::path::Path::new(&args[1])).expect("chain");
    let mesh = builtin_mesh(args.get(2).map_or("bunny", |s| s.as_str())).expect("mesh");
    let light = Light {
        direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
        intensity: 1.0,
    };
    let scene = Scene::new(
        mesh,
        Material::new(&chain, 0.05),
        vec![light],
        Surface {
            kd: DEFAULT_KD,
            ks: DEFAULT_KS,
            ..Surface::default()
        },
    );
    let (c, r) = scene.mesh.bounding_sphere();
    println!("distance  m  texels(tsl)  texels(full)  FLIP(tsl vs tsl-full)");
    for d in [2.0f32, 4.0, 8.0, 16.0, 32.0] {
        let cam = Camera::framing(c, r, d, 256, 256);
        let f = |mode| {
            render(
                &scene,
                &cam,
                &RenderOptions {
                    mode,
                    distant_override: Some(99),
                    ..Default::default()
                },
            )
            .unwrap()
        };
        let (t, full) = (f(Mode::Tsl), f(Mode::TslFull));
        println!(
            "{d:8.1}  {}  {:11}  {:12}  {:.4}",
            t.stats.level_m,
            t.stats.texels_shaded,
            full.stats.texels_shaded,
            mipfit_report::metrics::flip(&full.image, &t.image)
        );
    }
}
