//! Chain previews: file names, formats and values.

mod common;

use common::random_chain;
use image::DynamicImage;
use mipfit_io::preview::{normal_preview_value, power_preview_value};
use mipfit_io::{write_previews, IoError};

#[test]
fn previews_per_level() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("previews/nested");
    let chain = random_chain(5, 3, 3, |_, _| 1.0);
    let files = write_previews(&out, &chain, false).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "level-00-normal.png",
            "level-00-power.png",
            "level-01-normal.png",
            "level-01-power.png",
            "level-02-normal.png",
            "level-02-power.png"
        ]
    );
    let normal = image::open(&files[0]).unwrap();
    let DynamicImage::ImageRgb8(normal) = normal else {
        panic!("normal preview is not RGB8")
    };
    assert_eq!(normal.dimensions(), (5, 3));
    let lobe = chain.levels[0].lobes[7]; // (2, 1)
    assert_eq!(normal.get_pixel(2, 1).0, lobe.n.map(normal_preview_value));

    let power = image::open(&files[3]).unwrap();
    let DynamicImage::ImageLuma16(power) = power else {
        panic!("power preview is not L16")
    };
    assert_eq!(power.dimensions(), (2, 1));
    assert_eq!(
        power.get_pixel(1, 0).0[0],
        power_preview_value(chain.levels[1].lobes[1].p)
    );

    let e = write_previews(&out, &chain, false).unwrap_err();
    assert!(matches!(e, IoError::OutputExists { .. }), "{e}");
    assert_eq!(write_previews(&out, &chain, true).unwrap(), files);
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        6,
        "no temporary files left"
    );
}
