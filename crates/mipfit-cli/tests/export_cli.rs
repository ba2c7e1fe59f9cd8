//! Black-box tests of `mipfit export`, `mipfit fit --format` and `mipfit eval --exported`:
//! every format writes its files with the chain's level count and sizes (read back: KTX2
//! vkFormat, levelCount and the DFD's transfer function; DDS mip count and DXGI format; PNG
//! sizes and bit depth), 8-bit normals decode to unit length within quantization, the error
//! each format adds stays below its bound, bad input fails with one line naming the file and
//! exit 3 and leaves no files, exporting twice gives the same bytes, and the KTX2 outputs pass
//! KTX-Software's `ktx2check` (4.0, run with no standard input and a hard time limit).
//!
//! Inputs are made here: a 64×48 normal map with a 64×48 roughness map, made into a chain with
//! the closed-form linear method (the fit's cost is not what is tested), and a 12×10 chain,
//! whose size UASTC refuses.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{entries, fails, ok, run_with_timeout, write_grey_map, write_normal_map};

/// Bounds on what each format adds (`eval --exported`), measured on the inputs here and set
/// with a margin (see the comment at each).
struct Bounds {
    mean_angle: f64,
    max_angle: f64,
    mean_rho: f64,
    max_rho: f64,
}

/// A scratch directory: `in/` with the maps and chains, `out/` for the exports.
struct Scratch {
    _tmp: tempfile::TempDir,
    input: PathBuf,
    out: PathBuf,
}

impl Scratch {
    fn new() -> Self {
        let tmp = tempfile::tempdir().unwrap();
        let input = tmp.path().join("in");
        let out = tmp.path().join("out");
        std::fs::create_dir(&input).unwrap();
        std::fs::create_dir(&out).unwrap();
        write_normal_map(&input.join("n.png"), 64, 48);
        write_grey_map(&input.join("r.png"), 64, 48);
        write_normal_map(&input.join("odd.png"), 12, 10);
        // A metallic-roughness image of another size (resized to each level).
        let mr =
            image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([200 + x as u8, 17, 30 * y as u8]));
        mr.save(input.join("mr.png")).unwrap();
        std::fs::write(input.join("not-a-chain.ktx2"), b"not a chain").unwrap();
        write_grey_map(&input.join("r-odd.png"), 12, 10);
        for (map, rough, chain) in [
            ("n.png", "r.png", "c.ktx2"),
            ("odd.png", "r-odd.png", "odd.ktx2"),
        ] {
            let arg = |name: &str| input.join(name).display().to_string();
            ok(&[
                "-q".to_string(),
                "fit".into(),
                arg(map),
                "--roughness-map".into(),
                arg(rough),
                "--method".into(),
                "linear".into(),
                "-o".into(),
                arg(chain),
            ]);
        }
        Scratch {
            _tmp: tmp,
            input,
            out,
        }
    }

    fn chain(&self) -> PathBuf {
        self.input.join("c.ktx2")
    }

    /// `mipfit export CHAIN --format F -o out/<name> EXTRA...`; returns the files it wrote.
    fn export(&self, chain: &Path, format: &str, name: &str, extra: &[&str]) -> Vec<PathBuf> {
        let before = entries(&self.out);
        let mut args = vec![
            "-q".to_string(),
            "export".into(),
            chain.display().to_string(),
            "--format".into(),
            format.into(),
            "-o".into(),
            self.out.join(name).display().to_string(),
        ];
        args.extend(
            extra
                .iter()
                .map(|s| s.replace("{in}", &self.input.display().to_string())),
        );
        let r = ok(&args);
        let written: Vec<PathBuf> = r.stdout.lines().map(PathBuf::from).collect();
        let after = entries(&self.out);
        let new: Vec<&String> = after.iter().filter(|e| !before.contains(e)).collect();
        assert_eq!(
            new.len(),
            written.len(),
            "{args:?}: new files {new:?}, listed {written:?}"
        );
        written
    }
}

/// Level sizes of the 64×48 chain.
const SIZES: [(u32, u32); 7] = [(64, 48), (32, 24), (16, 12), (8, 6), (4, 3), (2, 1), (1, 1)];

fn names(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

/// Header facts of a KTX2 file: (vkFormat, width, height, levelCount, supercompression,
/// transfer function, colour model).
fn ktx2_facts(path: &Path) -> (u32, u32, u32, u32, u32, u32, u32) {
    let b = std::fs::read(path).unwrap();
    let u = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    assert_eq!(&b[..12], &ktx2::MAGIC, "{}", path.display());
    let dfd = u(48) as usize;
    // DFD: total size, then the basic block: vendor/type word, version/size word, then
    // colorModel | primaries << 8 | transfer << 16 | flags << 24.
    let word = u(dfd + 12);
    let model = word & 0xff;
    let transfer = (word >> 16) & 0xff;
    (u(12), u(20), u(24), u(40), u(44), transfer, model)
}

const KHR_DF_TRANSFER_LINEAR: u32 = 1;
const KHR_DF_MODEL_RGBSDA: u32 = 1;
const KHR_DF_MODEL_UASTC: u32 = 166;

#[test]
fn every_format_writes_the_chains_levels() {
    let s = Scratch::new();
    let c = s.chain();

    // ktx2: RGBA8 normals, R8 roughness.
    let f = s.export(&c, "ktx2", "a.ktx2", &[]);
    assert_eq!(names(&f), ["a.ktx2", "a_roughness.ktx2"]);
    assert_eq!(
        ktx2_facts(&f[0]),
        (
            37,
            64,
            48,
            7,
            0,
            KHR_DF_TRANSFER_LINEAR,
            KHR_DF_MODEL_RGBSDA
        )
    );
    assert_eq!(
        ktx2_facts(&f[1]),
        (9, 64, 48, 7, 0, KHR_DF_TRANSFER_LINEAR, KHR_DF_MODEL_RGBSDA)
    );

    // ktx2 with a packed metallic-roughness image.
    let f = s.export(&c, "ktx2", "p.ktx2", &["--pack-mr", "{in}/mr.png"]);
    assert_eq!(names(&f), ["p.ktx2", "p_orm.ktx2"]);
    assert_eq!(ktx2_facts(&f[1]).0, 37);
    // R (occlusion) and B (metallic) come from the image: level 0 is it resized to 64×48.
    let orm = std::fs::read(&f[1]).unwrap();
    let r = ktx2::Reader::new(&orm[..]).unwrap();
    let l0 = r.levels().next().unwrap().data;
    assert_eq!(l0.len(), 64 * 48 * 4);
    for t in l0.chunks_exact(4) {
        assert!(t[0] >= 199 && t[3] == 255, "ORM texel {t:?}");
    }

    // ktx2-uastc, plain and RDO + zstd.
    let f = s.export(&c, "ktx2-uastc", "u.ktx2", &[]);
    assert_eq!(names(&f), ["u.ktx2", "u_roughness.ktx2"]);
    for p in &f {
        assert_eq!(
            ktx2_facts(p),
            (0, 64, 48, 7, 0, KHR_DF_TRANSFER_LINEAR, KHR_DF_MODEL_UASTC)
        );
    }
    let f = s.export(&c, "ktx2-uastc", "z.ktx2", &["--rdo", "--zstd", "5"]);
    for p in &f {
        assert_eq!(
            ktx2_facts(p),
            (0, 64, 48, 7, 2, KHR_DF_TRANSFER_LINEAR, KHR_DF_MODEL_UASTC)
        );
    }

    // dds: BC5 + BC4, and BC7 + BC4.
    for (name, extra, normal_format) in [
        ("d.dds", &[][..], ddsfile::DxgiFormat::BC5_UNorm),
        ("e.dds", &["--bc7"][..], ddsfile::DxgiFormat::BC7_UNorm),
    ] {
        let f = s.export(&c, "dds", name, extra);
        let stem = name.trim_end_matches(".dds");
        assert_eq!(
            names(&f),
            [name.to_string(), format!("{stem}_roughness.dds")]
        );
        for (p, want) in f
            .iter()
            .zip([normal_format, ddsfile::DxgiFormat::BC4_UNorm])
        {
            let dds = ddsfile::Dds::read(&std::fs::read(p).unwrap()[..]).unwrap();
            assert_eq!(dds.get_dxgi_format(), Some(want), "{}", p.display());
            assert_eq!(dds.get_num_mipmap_levels(), 7);
            assert_eq!((dds.get_width(), dds.get_height()), (64, 48));
        }
    }

    // png: one normal and one roughness file per level, 8 and 16 bit.
    for (bits, color_n, color_r) in [
        ("8", image::ColorType::Rgb8, image::ColorType::L8),
        ("16", image::ColorType::Rgb16, image::ColorType::L16),
    ] {
        let name = format!("g{bits}.png");
        let f = s.export(&c, "png", &name, &["--bits", bits]);
        assert_eq!(f.len(), 14);
        for (l, &(w, h)) in SIZES.iter().enumerate() {
            let n = image::open(s.out.join(format!("g{bits}_{l}.png"))).unwrap();
            let r = image::open(s.out.join(format!("g{bits}_roughness_{l}.png"))).unwrap();
            assert_eq!((n.width(), n.height(), n.color()), (w, h, color_n));
            assert_eq!((r.width(), r.height(), r.color()), (w, h, color_r));
        }
    }
}

/// The largest `| |2v − 1| − 1 |` of the 8-bit normals of `texels` (RGB of each).
fn max_length_error<'a>(texels: impl Iterator<Item = &'a [u8]>) -> f64 {
    texels
        .map(|t| {
            let v: Vec<f64> = t[..3]
                .iter()
                .map(|&c| c as f64 / 255.0 * 2.0 - 1.0)
                .collect();
            ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 1.0).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn eight_bit_normals_are_unit_length_within_quantization() {
    // Each component is off by at most half a step, 1/255 in [−1, 1]: the length by at most
    // sqrt(3)/255.
    let bound = 3f64.sqrt() / 255.0;
    let s = Scratch::new();
    let f = s.export(&s.chain(), "ktx2", "a.ktx2", &[]);
    let bytes = std::fs::read(&f[0]).unwrap();
    let r = ktx2::Reader::new(&bytes[..]).unwrap();
    for (l, level) in r.levels().enumerate() {
        let e = max_length_error(level.data.chunks_exact(4));
        assert!(e <= bound, "ktx2 level {l}: length off by {e} > {bound}");
    }
    s.export(&s.chain(), "png", "g.png", &[]);
    for l in 0..SIZES.len() {
        let img = image::open(s.out.join(format!("g_{l}.png")))
            .unwrap()
            .to_rgb8();
        let e = max_length_error(img.pixels().map(|p| &p.0[..]));
        assert!(e <= bound, "png level {l}: length off by {e} > {bound}");
    }
}

/// `mipfit eval CHAIN --exported FILE --json`: per level (mean angle, max angle, mean |Δρ|,
/// max |Δρ|).
fn eval_exported(chain: &Path, file: &Path) -> Vec<[f64; 4]> {
    let r = ok(&[
        "-q".to_string(),
        "eval".into(),
        chain.display().to_string(),
        "--exported".into(),
        file.display().to_string(),
        "--json".into(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    v["levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            [
                "mean_angle_deg",
                "max_angle_deg",
                "mean_abs_roughness",
                "max_abs_roughness",
            ]
            .map(|k| l[k].as_f64().unwrap())
        })
        .collect()
}

#[test]
fn eval_exported_reports_errors_below_the_bounds() {
    let s = Scratch::new();
    let c = s.chain();
    // RGBA8 / R8 and 8-bit PNG: quantization only, ≤ 0.5° by the brief's bound (the worst
    // case of half a step per component is about 0.39°), |Δρ| ≤ half a step (0.5/255) + rounding.
    let q8 = Bounds {
        mean_angle: 0.5,
        max_angle: 0.5,
        mean_rho: 0.5 / 255.0 + 1e-6,
        max_rho: 0.5 / 255.0 + 1e-6,
    };
    // 16-bit PNG: 257 times finer.
    let q16 = Bounds {
        mean_angle: 0.01,
        max_angle: 0.01,
        mean_rho: 1e-5,
        max_rho: 1e-5,
    };
    // The compressed formats, measured on this chain (a high-frequency map, sin(1.3x): the
    // hard case for 4×4 blocks; the largest per-level mean and max) and set about 1.5× above:
    // UASTC 2.78° / 8.70°, |Δρ| 0.0008 / 0.020; UASTC RDO + zstd 3.58° / 14.6°, |Δρ| the same;
    // BC5 1.48° / 4.03°, BC7 2.05° / 6.16°; BC4 |Δρ| 0.0017 / 0.037.
    let uastc = Bounds {
        mean_angle: 4.0,
        max_angle: 13.0,
        mean_rho: 0.002,
        max_rho: 0.03,
    };
    let rdo = Bounds {
        mean_angle: 5.5,
        max_angle: 22.0,
        mean_rho: 0.002,
        max_rho: 0.03,
    };
    let bc5 = Bounds {
        mean_angle: 2.25,
        max_angle: 6.0,
        mean_rho: 0.0035,
        max_rho: 0.055,
    };
    let bc7 = Bounds {
        mean_angle: 3.0,
        max_angle: 9.3,
        mean_rho: 0.0035,
        max_rho: 0.055,
    };
    let cases: Vec<(&str, &str, Vec<&str>, &Bounds)> = vec![
        ("ktx2", "a.ktx2", vec![], &q8),
        ("ktx2", "p.ktx2", vec!["--pack-mr", "{in}/mr.png"], &q8),
        ("png", "g.png", vec![], &q8),
        ("png", "h.png", vec!["--bits", "16"], &q16),
        ("ktx2-uastc", "u.ktx2", vec![], &uastc),
        ("ktx2-uastc", "z.ktx2", vec!["--rdo", "--zstd", "5"], &rdo),
        ("dds", "d.dds", vec![], &bc5),
        ("dds", "e.dds", vec!["--bc7"], &bc7),
    ];
    let mut failures = Vec::new();
    for (format, name, extra, b) in cases {
        let f = s.export(&c, format, name, &extra);
        let levels = eval_exported(&c, &f[0]);
        assert_eq!(levels.len(), SIZES.len(), "{name}");
        for (l, e) in levels.iter().enumerate() {
            println!("{format} {extra:?} level {l}: mean {:.4}° max {:.4}° mean |Δρ| {:.5} max |Δρ| {:.5}", e[0], e[1], e[2], e[3]);
            if !(e[0] <= b.mean_angle && e[1] <= b.max_angle) {
                failures.push(format!("{name} level {l}: angles {e:?}"));
            }
            if !(e[2] <= b.mean_rho && e[3] <= b.max_rho) {
                failures.push(format!("{name} level {l}: |Δρ| {e:?}"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "above the bounds:\n{}",
        failures.join("\n")
    );
}

#[test]
fn bad_input_fails_with_one_line_and_writes_nothing() {
    let s = Scratch::new();
    let before = entries(&s.out);
    let out = |name: &str| s.out.join(name).display().to_string();
    let not_chain = s.input.join("not-a-chain.ktx2");
    // Not a chain.
    fails(
        &[
            "export",
            &not_chain.display().to_string(),
            "--format",
            "ktx2",
            "-o",
            &out("a.ktx2"),
        ],
        3,
        "not-a-chain.ktx2",
    );
    // UASTC needs a multiple of 4: the 12×10 chain is refused.
    let odd = s.input.join("odd.ktx2");
    let r = fails(
        &[
            "export",
            &odd.display().to_string(),
            "--format",
            "ktx2-uastc",
            "-o",
            &out("u.ktx2"),
        ],
        3,
        "odd.ktx2",
    );
    assert!(r.stderr.contains("multiples of 4"), "{}", r.stderr);
    assert_eq!(entries(&s.out), before, "a refused export left files");
    // An existing output is refused without --force and kept; with --force it is replaced.
    let chain = s.chain().display().to_string();
    std::fs::write(s.out.join("x_roughness.ktx2"), b"keep").unwrap();
    let r = fails(
        &["export", &chain, "--format", "ktx2", "-o", &out("x.ktx2")],
        3,
        "x_roughness.ktx2",
    );
    assert!(r.stderr.contains("--force"), "{}", r.stderr);
    assert_eq!(
        std::fs::read(s.out.join("x_roughness.ktx2")).unwrap(),
        b"keep"
    );
    assert!(
        !s.out.join("x.ktx2").exists(),
        "a refused export wrote x.ktx2"
    );
    ok(&[
        "-q",
        "export",
        &chain,
        "--format",
        "ktx2",
        "-o",
        &out("x.ktx2"),
        "--force",
    ]);
    assert_ne!(
        std::fs::read(s.out.join("x_roughness.ktx2")).unwrap(),
        b"keep"
    );
    // The input is never overwritten, not even with --force.
    let before_chain = std::fs::read(s.chain()).unwrap();
    let r = mipfit_raw(&[
        "export", &chain, "--format", "ktx2", "-o", &chain, "--force",
    ]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert_eq!(std::fs::read(s.chain()).unwrap(), before_chain);
    // No temporary files anywhere.
    for e in entries(&s.out).iter().chain(entries(&s.input).iter()) {
        assert!(!e.ends_with(".tmp"), "temporary file left: {e}");
    }
}

fn mipfit_raw(args: &[&str]) -> common::Run {
    common::mipfit(args)
}

#[test]
fn exporting_twice_gives_identical_bytes() {
    let s = Scratch::new();
    let c = s.chain();
    for (format, ext, extra) in [
        ("ktx2", "ktx2", vec![]),
        ("ktx2-uastc", "ktx2", vec!["--rdo", "--zstd", "9"]),
        ("dds", "dds", vec![]),
        ("dds", "dds", vec!["--bc7"]),
        ("png", "png", vec!["--bits", "16"]),
    ] {
        let tag = format!("{format}{}", extra.join(""));
        let a = s.export(&c, format, &format!("{tag}-a.{ext}"), &extra);
        let b = s.export(&c, format, &format!("{tag}-b.{ext}"), &extra);
        for (x, y) in a.iter().zip(&b) {
            assert!(
                std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
                "{} and {} differ",
                x.display(),
                y.display()
            );
        }
    }
}

#[test]
fn fit_writes_the_chain_and_the_engine_files_beside_it() {
    let s = Scratch::new();
    let out = s.out.join("rock.ktx2");
    ok(&[
        "-q".to_string(),
        "fit".into(),
        s.input.join("n.png").display().to_string(),
        "--method".into(),
        "linear".into(),
        "--format".into(),
        "dds".into(),
        "-o".into(),
        out.display().to_string(),
    ]);
    assert_eq!(
        entries(&s.out),
        ["rock.ktx2", "rock_engine.dds", "rock_engine_roughness.dds"]
    );
    // A second run without --force is refused before the fit, naming the first existing file.
    fails(
        &[
            "fit".to_string(),
            s.input.join("n.png").display().to_string(),
            "--format".into(),
            "dds".into(),
            "-o".into(),
            out.display().to_string(),
        ],
        3,
        "rock.ktx2",
    );
    // A flag of another format is a usage error.
    fails(
        &[
            "fit".to_string(),
            s.input.join("n.png").display().to_string(),
            "--format".into(),
            "dds".into(),
            "--zstd".into(),
            "3".into(),
            "-o".into(),
            s.out.join("other.ktx2").display().to_string(),
        ],
        1,
        "--zstd",
    );
    assert_eq!(
        entries(&s.out),
        ["rock.ktx2", "rock_engine.dds", "rock_engine_roughness.dds"]
    );
}

// ---------------------------------------------------------------------------------------------
// ktx2check (KTX-Software 4.0)
// ---------------------------------------------------------------------------------------------

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn required() -> bool {
    std::env::var("MIPFIT_REQUIRE_VALIDATORS").is_ok_and(|v| v == "1")
}

/// Most time one `ktx2check` may take: a small file is checked in milliseconds, so this only
/// catches a tool that hangs (an earlier version of this test did, waiting on standard input).
const KTX2CHECK_LIMIT: Duration = Duration::from_secs(60);

#[test]
fn ktx2_outputs_pass_ktx2check() {
    let tool = std::env::var_os("MIPFIT_KTX2CHECK")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".tools/bin/ktx2check"));
    if !tool.is_file() {
        let message = format!(
            "ktx2check not found at {} (run tools/ktx/build-ktx2check.sh)",
            tool.display()
        );
        assert!(!required(), "{message} (MIPFIT_REQUIRE_VALIDATORS=1)");
        println!("SKIP: {message}");
        return;
    }
    let s = Scratch::new();
    let c = s.chain();
    let mut files = s.export(&c, "ktx2", "a.ktx2", &[]);
    files.extend(s.export(&c, "ktx2", "p.ktx2", &["--pack-mr", "{in}/mr.png"]));
    files.extend(s.export(&c, "ktx2-uastc", "u.ktx2", &[]));
    files.extend(s.export(&c, "ktx2-uastc", "r.ktx2", &["--rdo"]));
    files.extend(s.export(&c, "ktx2-uastc", "z.ktx2", &["--zstd", "5"]));
    // An anisotropic chain: its companion and its anisotropy textures too.
    let aniso = s.input.join("aniso.ktx2");
    ok(&[
        "-q".to_string(),
        "fit".into(),
        s.input.join("n.png").display().to_string(),
        "--brdf".into(),
        "ggx".into(),
        "--lobe".into(),
        "aniso".into(),
        "-o".into(),
        aniso.display().to_string(),
    ]);
    files.push(s.input.join("aniso.aniso.ktx2"));
    files.extend(s.export(&aniso, "ktx2", "an.ktx2", &[]));
    files.extend(s.export(&aniso, "ktx2-uastc", "au.ktx2", &[]));
    for file in &files {
        let mut cmd = Command::new(&tool);
        cmd.arg(file);
        let r = run_with_timeout(
            cmd,
            &format!("ktx2check {}", file.display()),
            KTX2CHECK_LIMIT,
        );
        println!(
            "ktx2check {}: exit {}\n{}{}",
            file.display(),
            r.code,
            r.stdout,
            r.stderr
        );
        assert_eq!(
            r.code,
            0,
            "ktx2check rejected {}:\n{}{}",
            file.display(),
            r.stdout,
            r.stderr
        );
        for line in r.stdout.lines().map(str::trim) {
            let expected = line.is_empty()
                || line.starts_with("Issues in: ")
                || (line.starts_with("WARNING: Custom metadata \"mipfit.")
                    && line.ends_with("\" found."));
            assert!(
                expected,
                "ktx2check reported an issue in {}: {line}",
                file.display()
            );
        }
    }
}

/// `fit --brdf ggx --lobe aniso` writes the chain and its anisotropy companion; `export`
/// adds the anisotropy texture (RG = direction·0.5 + 0.5, B = strength) in every format, with
/// every level, and the 8-bit KTX2 holds exactly the chain's values quantized.
#[test]
fn anisotropic_chains_export_their_anisotropy_in_every_format() {
    let s = Scratch::new();
    let chain = s.input.join("brushed.ktx2");
    let fit = |extra: &[&str]| {
        let mut args = vec![
            "-q".to_string(),
            "fit".into(),
            s.input.join("n.png").display().to_string(),
            "-o".into(),
            chain.display().to_string(),
        ];
        args.extend(extra.iter().map(|a| a.to_string()));
        args
    };
    // Anisotropic lobes are GGX's.
    fails(&fit(&["--lobe", "aniso"]), 1, "--lobe aniso");
    ok(&fit(&["--brdf", "ggx", "--lobe", "aniso"]));
    let companion = s.input.join("brushed.aniso.ktx2");
    assert!(companion.is_file());
    // The companion alone existing is enough to refuse a second run before the fit.
    std::fs::rename(&chain, s.input.join("moved.ktx2")).unwrap();
    fails(
        &fit(&["--brdf", "ggx", "--lobe", "aniso"]),
        3,
        "brushed.aniso.ktx2",
    );
    std::fs::rename(s.input.join("moved.ktx2"), &chain).unwrap();

    let read = mipfit_io::read_chain(&chain).unwrap();
    let aniso = read
        .aniso
        .as_ref()
        .expect("the chain reads with its anisotropy");
    assert!(
        aniso[1..]
            .iter()
            .any(|m| m.texels.iter().any(|a| a.s > 0.1)),
        "some coarse texel is anisotropic"
    );
    assert!(
        aniso[0].texels.iter().all(|a| a.s == 0.0),
        "level 0 is the isotropic input"
    );

    let files = s.export(&chain, "ktx2", "b.ktx2", &[]);
    assert_eq!(
        names(&files),
        ["b.ktx2", "b_roughness.ktx2", "b_anisotropy.ktx2"]
    );
    let (vk, w, h, levels, _, transfer, _) = ktx2_facts(&files[2]);
    assert_eq!(
        (vk, w, h, levels, transfer),
        (37, 64, 48, 7, KHR_DF_TRANSFER_LINEAR)
    );
    let bytes = std::fs::read(&files[2]).unwrap();
    let info = mipfit_io::ktx2_info(&bytes).unwrap();
    for (l, map) in aniso.iter().enumerate() {
        let lv = &info.levels[l];
        let data = &bytes[lv.byte_offset as usize..(lv.byte_offset + lv.byte_length) as usize];
        let q = |v: f32| ((v.clamp(0.0, 1.0) * 255.0).round()) as u8;
        for (t, a) in data.chunks(4).zip(&map.texels) {
            let want = [q(a.d[0] * 0.5 + 0.5), q(a.d[1] * 0.5 + 0.5), q(a.s), 255];
            assert_eq!(t, want, "level {l}");
        }
    }
    let files = s.export(&chain, "ktx2-uastc", "u.ktx2", &[]);
    assert_eq!(
        names(&files),
        ["u.ktx2", "u_roughness.ktx2", "u_anisotropy.ktx2"]
    );
    let (_, _, _, levels, _, _, model) = ktx2_facts(&files[2]);
    assert_eq!((levels, model), (7, KHR_DF_MODEL_UASTC));
    let files = s.export(&chain, "dds", "d.dds", &[]);
    assert_eq!(
        names(&files),
        ["d.dds", "d_roughness.dds", "d_anisotropy.dds"]
    );
    let files = s.export(&chain, "png", "p.png", &[]);
    let aniso_pngs: Vec<String> = names(&files)
        .into_iter()
        .filter(|n| n.starts_with("p_anisotropy_"))
        .collect();
    assert_eq!(aniso_pngs.len(), 7, "{aniso_pngs:?}");
    let img = image::open(s.out.join("p_anisotropy_1.png")).unwrap();
    assert_eq!((img.width(), img.height()), SIZES[1]);
    assert_eq!(img.color(), image::ColorType::Rgb8);
}
