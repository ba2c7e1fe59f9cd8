//! KTX2 chain files: exact layout, bit-exact round trips, companion k files, atomic writes, and
//! robustness of the reader against mutated files.

mod common;

use common::{assert_chains_bit_equal, random_chain, u32_at, u64_at, Rng};
use mipfit_io::{
    aniso_companion_path, decode_aniso_ktx2, decode_chain_ktx2, decode_chain_ktx2_with_k,
    encode_aniso_ktx2, encode_chain_ktx2, encode_k_ktx2, k_companion_path, ktx2_info, read_chain,
    validate_ktx2, write_chain, ErrorKind, IoError, Ktx2ErrorKind, Problem, ProblemId,
};

fn keys(bytes: &[u8]) -> Vec<(String, String)> {
    ktx2_info(bytes)
        .unwrap()
        .key_values
        .iter()
        .map(|(k, v)| (k.clone(), String::from_utf8(v.clone()).unwrap()))
        .collect()
}

#[test]
fn npot_5x3_round_trips_bit_exactly() {
    let chain = random_chain(5, 3, 1, |_, _| 0.75);
    assert_eq!(chain.levels.len(), 3);
    let bytes = encode_chain_ktx2(&chain);
    assert_eq!(validate_ktx2(&bytes), Vec::<Problem>::new());
    let back = decode_chain_ktx2(&bytes).unwrap();
    assert_chains_bit_equal(&chain, &back);
}

#[test]
fn layout_is_exact() {
    let chain = random_chain(5, 3, 2, |_, _| 0.75);
    let b = encode_chain_ktx2(&chain);
    assert_eq!(
        &b[..12],
        &[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]
    );
    let header: Vec<u32> = (0..13).map(|i| u32_at(&b, 12 + 4 * i)).collect();
    // vkFormat, typeSize, w, h, depth, layers, faces, levels, scheme, dfd off/len.
    assert_eq!(
        &header[..11],
        &[109, 4, 5, 3, 0, 0, 1, 3, 0, 80 + 3 * 24, 92]
    );
    assert_eq!(header[11], 80 + 3 * 24 + 92, "KVD follows the DFD");
    assert_eq!((u64_at(&b, 64), u64_at(&b, 72)), (0, 0), "no SGD");

    // Level index: level 0 first; data: smallest first, 16-aligned, level 0 ends the file.
    let idx: Vec<(u64, u64, u64)> = (0..3)
        .map(|l| {
            let at = 80 + 24 * l;
            (u64_at(&b, at), u64_at(&b, at + 8), u64_at(&b, at + 16))
        })
        .collect();
    let sizes = [5 * 3 * 16, 2 * 16, 16];
    for (l, &(off, len, ulen)) in idx.iter().enumerate() {
        assert_eq!((len, ulen), (sizes[l], sizes[l]), "level {l}");
        assert_eq!(off % 16, 0, "level {l} alignment");
    }
    assert!(
        idx[2].0 < idx[1].0 && idx[1].0 < idx[0].0,
        "smallest level stored first"
    );
    let kvd_end = (header[11] + header[12]) as u64;
    assert_eq!(idx[2].0, kvd_end.div_ceil(16) * 16);
    assert_eq!(idx[0].0 + idx[0].1, b.len() as u64);

    // Level 0 texel (1, 0) = (n, p) of lobe 1, little-endian f32.
    let lobe = chain.levels[0].lobes[1];
    let at = idx[0].0 as usize + 16;
    let v: Vec<f32> = (0..4)
        .map(|i| f32::from_bits(u32_at(&b, at + 4 * i)))
        .collect();
    assert_eq!(v, vec![lobe.n[0], lobe.n[1], lobe.n[2], lobe.p]);

    // Key/value data: sorted by key bytes, NUL-terminated values.
    let kv = keys(&b);
    let names: Vec<&str> = kv.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        names,
        [
            "KTXorientation",
            "KTXwriter",
            "mipfit.error",
            "mipfit.input",
            "mipfit.ks",
            "mipfit.method",
            "mipfit.power",
            "mipfit.version"
        ]
    );
    let version = env!("CARGO_PKG_VERSION");
    let value = |k: &str| kv.iter().find(|(n, _)| n == k).unwrap().1.clone();
    assert_eq!(value("KTXorientation"), "rd\0");
    assert_eq!(value("KTXwriter"), format!("mipfit {version}\0"));
    assert_eq!(value("mipfit.ks"), "0.75\0");
    assert_eq!(value("mipfit.method"), "fit\0");
    assert_eq!(value("mipfit.error"), "eq4\0");
    assert_eq!(value("mipfit.input"), "normal-y=up\0");
    assert_eq!(value("mipfit.power"), "power=64\0");
    assert_eq!(value("mipfit.version"), format!("{version}\0"));
}

#[test]
fn ktx2_crate_reads_our_files() {
    for (w, h) in [(5, 3), (8, 8), (1, 1), (6, 3), (1, 7)] {
        let chain = random_chain(w, h, 3, |_, _| 1.0);
        let bytes = encode_chain_ktx2(&chain);
        let reader = ktx2::Reader::new(&bytes[..]).expect("ktx2 crate parses our file");
        let header = reader.header();
        assert_eq!(header.format, Some(ktx2::Format::R32G32B32A32_SFLOAT));
        assert_eq!((header.pixel_width, header.pixel_height), (w, h));
        assert_eq!(header.level_count as usize, chain.levels.len());
        assert_eq!(
            reader.transfer_function(),
            Some(ktx2::TransferFunction::Linear)
        );
        assert_eq!(reader.color_primaries(), Some(ktx2::ColorPrimaries::BT709));
        for (level, data) in chain.levels.iter().zip(reader.levels()) {
            assert_eq!(data.data.len(), level.lobes.len() * 16);
            let p0 = f32::from_le_bytes(data.data[12..16].try_into().unwrap());
            assert_eq!(p0.to_bits(), level.lobes[0].p.to_bits());
        }
        assert_eq!(
            reader.writer().map(|w| w.trim_end_matches('\0')),
            Some(mipfit_io::ktx2::WRITER)
        );
        assert!(validate_ktx2(&bytes).is_empty(), "{w}x{h}");
        assert_chains_bit_equal(&chain, &decode_chain_ktx2(&bytes).unwrap());
    }
}

#[test]
fn per_texel_k_uses_a_companion_file() {
    let chain = random_chain(6, 3, 4, |l, t| 0.5 + (l * 10 + t) as f32 / 64.0);
    assert!(mipfit_io::chain_uniform_k(&chain).is_none());
    let main = encode_chain_ktx2(&chain);
    let k = encode_k_ktx2(&chain);
    assert!(validate_ktx2(&main).is_empty());
    assert_eq!(validate_ktx2(&k), Vec::<Problem>::new());
    let kinfo = ktx2_info(&k).unwrap();
    assert_eq!(
        (kinfo.vk_format, kinfo.type_size, kinfo.level_count),
        (100, 4, 3)
    );
    assert_eq!(kinfo.levels[0].byte_length, 6 * 3 * 4);
    assert_eq!(
        ktx2_info(&main).unwrap().value("mipfit.ks"),
        Some("per-texel")
    );

    let e = decode_chain_ktx2(&main).unwrap_err();
    assert_eq!(e.kind, Ktx2ErrorKind::NeedsCompanion);
    assert!(e.to_string().contains("per-texel"), "{e}");
    // A companion of another size: the companion is at fault, and says so.
    let other = encode_k_ktx2(&random_chain(3, 3, 5, |l, t| (l + t) as f32));
    let e = decode_chain_ktx2_with_k(&main, &other).unwrap_err();
    assert_eq!(
        (e.kind, e.in_companion),
        (Ktx2ErrorKind::Inconsistent, true)
    );
    assert!(
        e.to_string().starts_with("k file: 3x3 with 2 levels"),
        "{e}"
    );
    let e = decode_chain_ktx2_with_k(&main, &other[..100]).unwrap_err();
    assert_eq!((e.kind, e.in_companion), (Ktx2ErrorKind::Truncated, true));
    assert_chains_bit_equal(&chain, &decode_chain_ktx2_with_k(&main, &k).unwrap());

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.ktx2");
    let written = write_chain(&path, &chain, false).unwrap();
    assert_eq!(written, vec![path.clone(), dir.path().join("chain.k.ktx2")]);
    assert_eq!(std::fs::read(&path).unwrap(), main);
    assert_eq!(std::fs::read(&written[1]).unwrap(), k);
    assert_chains_bit_equal(&chain, &read_chain(&path).unwrap());

    // A companion of the wrong size names the companion.
    let other = random_chain(3, 3, 5, |l, t| (l + t) as f32);
    std::fs::write(k_companion_path(&path), encode_k_ktx2(&other)).unwrap();
    let e = read_chain(&path).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&k_companion_path(&path).display().to_string()),
        "{e}"
    );
    assert_eq!(e.kind(), ErrorKind::InvalidInput);

    // A missing companion is an I/O error on the companion.
    std::fs::remove_file(k_companion_path(&path)).unwrap();
    let e = read_chain(&path).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io, "{e}");
    assert!(e.to_string().contains("chain.k.ktx2"), "{e}");
}

/// `chain` with anisotropy: every level's texels get a direction and strength from `seed`.
fn with_aniso(mut chain: mipfit_core::ParamChain, seed: u64) -> mipfit_core::ParamChain {
    use mipfit_core::aniso::{Aniso, AnisoMap};
    let mut rng = Rng::new(seed);
    chain.aniso = Some(
        chain
            .levels
            .iter()
            .map(|m| AnisoMap {
                width: m.width,
                height: m.height,
                texels: (0..m.lobes.len())
                    .map(|_| {
                        let a = rng.f32() * std::f32::consts::TAU;
                        Aniso {
                            d: [a.cos(), a.sin()],
                            s: rng.f32(),
                        }
                    })
                    .collect(),
            })
            .collect(),
    );
    chain
        .info
        .extra
        .push(("lobe".to_string(), "aniso".to_string()));
    chain
}

#[test]
fn anisotropy_round_trips_through_its_companion_file() {
    let chain = with_aniso(random_chain(6, 3, 11, |_, _| 1.0), 12);
    let aniso = encode_aniso_ktx2(&chain);
    assert_eq!(validate_ktx2(&aniso), Vec::<Problem>::new());
    let info = ktx2_info(&aniso).unwrap();
    assert_eq!((info.vk_format, info.level_count), (109, 3));
    assert_eq!(info.value("mipfit.content"), Some("anisotropy"));
    let maps = decode_aniso_ktx2(&aniso, &chain).unwrap();
    assert_eq!(Some(&maps), chain.aniso.as_ref());

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("brushed.ktx2");
    let written = write_chain(&path, &chain, false).unwrap();
    assert_eq!(
        written,
        vec![path.clone(), dir.path().join("brushed.aniso.ktx2")]
    );
    assert_eq!(std::fs::read(&written[1]).unwrap(), aniso);
    let back = read_chain(&path).unwrap();
    assert_chains_bit_equal(&chain, &back);
    assert_eq!(back.aniso, chain.aniso);

    // A companion of another size, or with a strength outside [0, 1], names the companion.
    let a_path = aniso_companion_path(&path);
    std::fs::write(
        &a_path,
        encode_aniso_ktx2(&with_aniso(random_chain(3, 3, 5, |_, _| 1.0), 1)),
    )
    .unwrap();
    let e = read_chain(&path).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidInput, "{e}");
    assert!(
        e.to_string().starts_with(&a_path.display().to_string()),
        "{e}"
    );
    assert!(e.to_string().contains("anisotropy is 3x3"), "{e}");
    let mut bad = chain.clone();
    bad.aniso.as_mut().unwrap()[1].texels[0].s = 1.5;
    std::fs::write(&a_path, encode_aniso_ktx2(&bad)).unwrap();
    let e = read_chain(&path).unwrap_err();
    assert!(e.to_string().contains("strength outside [0, 1]"), "{e}");
    // A missing companion is an I/O error naming it.
    std::fs::remove_file(&a_path).unwrap();
    let e = read_chain(&path).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io, "{e}");
    assert!(e.to_string().contains("brushed.aniso.ktx2"), "{e}");
    // Anisotropy of the wrong shape is refused before anything is written.
    let mut short = chain.clone();
    short.aniso.as_mut().unwrap().pop();
    let other = dir.path().join("short.ktx2");
    assert!(write_chain(&other, &short, false).is_err());
    assert!(!other.exists() && !aniso_companion_path(&other).exists());
}

#[test]
fn write_chain_refuses_existing_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.ktx2");
    let chain = random_chain(4, 4, 6, |_, _| 1.0);
    assert_eq!(
        write_chain(&path, &chain, false).unwrap(),
        vec![path.clone()]
    );
    let e = write_chain(&path, &chain, false).unwrap_err();
    assert!(matches!(e, IoError::OutputExists { .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
    let chain2 = random_chain(4, 4, 7, |_, _| 1.0);
    write_chain(&path, &chain2, true).unwrap();
    assert_chains_bit_equal(&chain2, &read_chain(&path).unwrap());

    // A malformed chain is refused before anything is written.
    let mut bad = chain.clone();
    bad.levels[1].lobes.pop();
    let e = write_chain(&dir.path().join("bad.ktx2"), &bad, false).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");

    // Missing directory: I/O error.
    let e = write_chain(&dir.path().join("missing/out.ktx2"), &chain, false).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io, "{e}");

    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["out.ktx2"]);
}

#[test]
fn uniform_k_text_round_trips_exactly() {
    for k in [1.0f32, 0.1, 1.0e-7, 3.4028235e38, 0.333_333_34, 2.5e-3] {
        let chain = random_chain(2, 2, 8, |_, _| k);
        let back = decode_chain_ktx2(&encode_chain_ktx2(&chain)).unwrap();
        assert_eq!(back.levels[1].lobes[0].k.to_bits(), k.to_bits(), "{k}");
    }
}

/// The ids `validate_ktx2` finds, in order.
fn ids(bytes: &[u8]) -> Vec<ProblemId> {
    validate_ktx2(bytes).iter().map(|p| p.id).collect()
}

#[test]
fn validator_finds_planted_problems() {
    let good = encode_chain_ktx2(&random_chain(4, 2, 9, |_, _| 1.0));
    let kvd_off = u32_at(&good, 56) as usize;
    // (file, the problem it must report first, a part of its message)
    let mut cases: Vec<(Vec<u8>, ProblemId, &str)> = Vec::new();

    let mut trailing = good.clone();
    trailing.extend_from_slice(&[0; 16]);
    cases.push((
        trailing,
        ProblemId::TrailingBytes,
        "after the end of level 0",
    ));

    let mut type_size = good.clone();
    type_size[16] = 2;
    cases.push((type_size, ProblemId::TypeSizeMismatch, "typeSize is 2"));

    let mut dfd = good.clone();
    dfd[80 + 3 * 24 + 4 + 10] = 2; // transfer function sRGB
    cases.push((dfd, ProblemId::DfdNotLibktx, "DFD differs"));

    let mut unsorted = good.clone();
    // Rename the first key "KTXorientation" to "zTXorientation": it now sorts after "KTXwriter".
    let first_key = kvd_off + 4;
    assert_eq!(&unsorted[first_key..first_key + 3], b"KTX");
    unsorted[first_key] = b'z';
    cases.push((unsorted, ProblemId::KeysNotSorted, "not sorted"));

    let mut unterminated = good.clone();
    let len = u32_at(&good, kvd_off) as usize; // "KTXorientation\0rd\0" = 18
    unterminated[kvd_off + 4 + len - 1] = b'x';
    cases.push((
        unterminated,
        ProblemId::ValueNotTerminated,
        "NUL-terminated",
    ));

    let mut misaligned = good.clone();
    let off = u64_at(&good, 80) + 4;
    misaligned[80..88].copy_from_slice(&off.to_le_bytes());
    cases.push((
        misaligned,
        ProblemId::LevelMisaligned,
        "not a multiple of 16",
    ));

    let mut short = good.clone();
    short.truncate(good.len() - 8);
    cases.push((short, ProblemId::LevelPastEnd, "runs past the end"));

    let mut bad_ks = good.clone();
    let at = find(&bad_ks, b"mipfit.ks\0") + 10;
    bad_ks[at] = b'x'; // "1" -> "x"
    cases.push((bad_ks, ProblemId::KsInvalid, "mipfit.ks is 'x'"));

    for (bytes, id, needle) in &cases {
        let problems = validate_ktx2(bytes);
        let found = problems
            .iter()
            .find(|p| p.id == *id)
            .unwrap_or_else(|| panic!("{id:?} not found: {problems:?}"));
        assert!(found.message.contains(needle), "{found}");
        assert!(
            found
                .to_string()
                .starts_with(&format!("error[{}]: ", id.code())),
            "{found}"
        );
        let e = decode_chain_ktx2(bytes).unwrap_err();
        if *id == ProblemId::KsInvalid {
            // mipfit metadata is judged by the decoder, as before.
            assert_eq!(e.kind, Ktx2ErrorKind::InvalidValue, "{e}");
        } else {
            // The decoder names the first problem.
            assert_eq!(e.problem, Some(problems[0].id), "{e}");
            assert!(
                e.to_string()
                    .starts_with(&format!("invalid KTX2: {}", problems[0].message)),
                "{e}"
            );
        }
    }
    assert_eq!(
        decode_chain_ktx2(&cases[6].0).unwrap_err().kind,
        Ktx2ErrorKind::Truncated
    );
    assert_eq!(
        decode_chain_ktx2(&cases[1].0).unwrap_err().kind,
        Ktx2ErrorKind::Corrupt
    );

    // Warnings do not make the file invalid: a file without KTXwriter still decodes.
    let mut no_writer = good.clone();
    let at = find(&no_writer, b"KTXwriter\0");
    no_writer[at..at + 3].copy_from_slice(b"KTY"); // sorts after KTXorientation still
    assert_eq!(ids(&no_writer), vec![ProblemId::WriterMissing]);
    assert!(!validate_ktx2(&no_writer)[0].is_error());
    assert!(decode_chain_ktx2(&no_writer).is_ok());
}

fn find(haystack: &[u8], needle: &[u8]) -> usize {
    haystack
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("needle in file")
}

#[test]
fn a_foreign_rgba32f_file_gets_a_warning_not_an_error() {
    // The same chain without any mipfit.* key: k reads as 1, provenance unknown.
    let chain = random_chain(2, 2, 14, |_, _| 1.0);
    let good = encode_chain_ktx2(&chain);
    let mut foreign = good.clone();
    let mut at = 0;
    while let Some(i) = foreign[at..].windows(7).position(|w| w == b"mipfit.") {
        foreign[at + i..at + i + 7].copy_from_slice(b"other.x");
        at += i + 7;
    }
    assert_eq!(ids(&foreign), vec![ProblemId::NoMipfitMetadata]);
    let back = decode_chain_ktx2(&foreign).unwrap();
    assert_eq!(back.info.method, "unknown");
    assert_eq!(back.levels[0].lobes[0].k, 1.0);
}

/// Mutates a valid file a few hundred times (byte flips, truncation, u32 fields set to
/// 0 / 0xFFFFFFFF / small values) and checks that no entry point panics, and that a truncated
/// file never decodes.
#[test]
fn mutated_files_never_panic() {
    let chains = [
        random_chain(5, 3, 10, |_, _| 1.0),
        random_chain(4, 4, 11, |l, t| (l + t) as f32),
    ];
    let files: Vec<Vec<u8>> = vec![
        encode_chain_ktx2(&chains[0]),
        encode_chain_ktx2(&chains[1]),
        encode_k_ktx2(&chains[1]),
    ];
    let mut rng = Rng::new(12);
    let mut decoded = 0;
    for round in 0..600 {
        let src = &files[round % files.len()];
        let mut m = src.clone();
        let meta_end = (u32_at(src, 56) + u32_at(src, 60)) as usize;
        match rng.below(5) {
            0 => {
                for _ in 0..1 + rng.below(4) {
                    let i = rng.below(m.len());
                    m[i] ^= 1 << rng.below(8);
                }
            }
            1 => {
                let cut = rng.below(m.len());
                m.truncate(cut);
                assert!(decode_chain_ktx2(&m).is_err(), "truncated to {cut} decoded");
            }
            2 | 3 => {
                // A u32 field of the header, level index, DFD or KVD.
                let i = rng.below(meta_end / 4) * 4;
                let v: u32 = match rng.below(4) {
                    0 => 0,
                    1 => u32::MAX,
                    2 => rng.below(256) as u32,
                    _ => 0x8000_0000,
                };
                m[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
            _ => {
                let i = rng.below(m.len());
                m[i] = rng.next_u64() as u8;
                m.truncate(m.len() - rng.below(32).min(m.len()));
            }
        }
        let _ = ktx2_info(&m);
        let _ = validate_ktx2(&m);
        if decode_chain_ktx2(&m).is_ok() {
            decoded += 1;
        }
        let _ = decode_chain_ktx2_with_k(&m, &files[2]);
        let _ = decode_chain_ktx2_with_k(&files[1], &m);
    }
    // Flips inside level data keep a valid file; everything else should mostly fail.
    assert!(decoded < 600, "{decoded}");
}

#[test]
fn info_reports_levels_and_values() {
    let chain = random_chain(6, 3, 13, |_, _| 2.0);
    let bytes = encode_chain_ktx2(&chain);
    let info = ktx2_info(&bytes).unwrap();
    assert_eq!(
        (info.pixel_width, info.pixel_height, info.level_count),
        (6, 3, 3)
    );
    let dims: Vec<(u32, u32)> = info.levels.iter().map(|l| (l.width, l.height)).collect();
    assert_eq!(dims, vec![(6, 3), (3, 1), (1, 1)]);
    assert_eq!(info.value("mipfit.ks"), Some("2"));
    let dfd = info.dfd.as_ref().unwrap();
    assert_eq!(
        (dfd.color_model, dfd.color_primaries, dfd.transfer_function),
        (1, 1, 1)
    );
    assert_eq!(dfd.bytes_planes[0], 16);
    assert_eq!(dfd.samples.len(), 4);
    for (i, s) in dfd.samples.iter().enumerate() {
        assert_eq!(s.bit_offset as usize, 32 * i);
        assert_eq!(s.bit_length, 32);
        assert_eq!(s.channel_id, [0, 1, 2, 15][i]);
        assert_eq!(s.qualifiers, 0xC); // FLOAT | SIGNED
        assert_eq!((s.sample_lower, s.sample_upper), (0xBF80_0000, 0x3F80_0000));
    }
    assert!(ktx2_info(&bytes[..79]).is_err());
    assert!(ktx2_info(
        b"not a ktx2 file at all, but long enough to hold a header of eighty bytes!!!!!!!"
    )
    .is_err());
}
