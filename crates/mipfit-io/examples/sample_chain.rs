//! Writes a small synthetic parameter chain as KTX2, e.g. to feed a KTX2 validator by hand:
//!
//! ```text
//! cargo run -p mipfit-io --example sample_chain -- out.ktx2 6 3
//! .tools/bin/ktx2check out.ktx2
//! ```
//!
//! The chain is a bump (normals tilting away from the centre) with powers falling from 1000 at
//! the centre to 10 at the border; coarser levels are plain averages, not fits.

use std::path::PathBuf;

use mipfit_core::chain::{level_count, level_size};
use mipfit_core::{ChainInfo, Lobe, LobeMap, ParamChain};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, w, h) = match args.as_slice() {
        [p] => (PathBuf::from(p), 8, 8),
        [p, w, h] => (
            PathBuf::from(p),
            w.parse().expect("width"),
            h.parse().expect("height"),
        ),
        _ => {
            eprintln!("usage: sample_chain OUT.ktx2 [WIDTH HEIGHT]");
            std::process::exit(1);
        }
    };
    let levels = (0..level_count(w, h))
        .map(|l| {
            let (lw, lh) = (level_size(w, l), level_size(h, l));
            let lobes = (0..lh)
                .flat_map(|y| (0..lw).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let u = (x as f32 + 0.5) / lw as f32 * 2.0 - 1.0;
                    let v = (y as f32 + 0.5) / lh as f32 * 2.0 - 1.0;
                    let (nx, ny) = (0.5 * u, 0.5 * v);
                    let nz = (1.0 - nx * nx - ny * ny).sqrt();
                    let r = (u * u + v * v).sqrt().min(1.0);
                    Lobe {
                        n: [nx, ny, nz],
                        k: 1.0,
                        p: 1000.0 * (0.01f32).powf(r),
                    }
                })
                .collect();
            LobeMap {
                width: lw,
                height: lh,
                lobes,
            }
        })
        .collect();
    let chain = ParamChain {
        levels,
        info: ChainInfo {
            brdf: Default::default(),
            method: "sample".into(),
            error_integral: "none".into(),
            input_convention: "normal-y=up".into(),
            power_source: "synthetic".into(),
            extra: Vec::new(),
        },
        aniso: None,
    };
    match mipfit_io::write_chain(&path, &chain, true) {
        Ok(files) => {
            for f in files {
                println!("wrote {}", f.display());
            }
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(match e.kind() {
                mipfit_io::ErrorKind::Io => 2,
                mipfit_io::ErrorKind::InvalidInput => 3,
            });
        }
    }
}
