//! Frames that cannot be rendered fail with the right [`GpuError`], never a panic or a hang.
//! Skips without an adapter (see `mipfit_gpu_tests::renderer`).

use mipfit_gpu::GpuError;
use mipfit_gpu_tests::{camera, renderer, scene};
use mipfit_render::render::{Mode, RenderError, RenderOptions};

#[test]
fn an_image_above_the_texture_limit_is_too_large_and_names_the_limit() {
    let Some(mut gpu) = renderer() else {
        return;
    };
    let limit = gpu.limits().max_texture_dimension_2d;
    let scene = scene("plane");
    let mut cam = camera(&scene, 3.0, 0.0, 16);
    cam.width = limit + 1;
    let err = gpu
        .render(&scene, &cam, &RenderOptions::default())
        .unwrap_err();
    assert!(
        matches!(
            err,
            GpuError::TooLarge {
                limit_name: "max_texture_dimension_2d",
                ..
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("max_texture_dimension_2d") && msg.contains(&limit.to_string()),
        "{msg}"
    );
}

#[test]
fn the_cpu_renderers_conditions_are_render_errors() {
    let Some(mut gpu) = renderer() else {
        return;
    };
    let scene = scene("sphere");
    let inside = camera(&scene, 0.5, 0.0, 16);
    let err = gpu
        .render(&scene, &inside, &RenderOptions::default())
        .unwrap_err();
    assert!(
        matches!(err, GpuError::Render(RenderError::CameraInside)),
        "{err:?}"
    );
    let cam = camera(&scene, 3.0, 0.0, 16);
    let opts = RenderOptions {
        mode: Mode::Reference,
        spp: 3,
        ..RenderOptions::default()
    };
    let err = gpu.render(&scene, &cam, &opts).unwrap_err();
    assert!(
        matches!(err, GpuError::Render(RenderError::BadSpp(3))),
        "{err:?}"
    );
    let mut empty = cam;
    empty.width = 0;
    let err = gpu
        .render(&scene, &empty, &RenderOptions::default())
        .unwrap_err();
    assert!(
        matches!(err, GpuError::Render(RenderError::EmptyImage)),
        "{err:?}"
    );
    // The renderer still works afterwards.
    gpu.render(&scene, &cam, &RenderOptions::default())
        .expect("a good frame after errors");
}
