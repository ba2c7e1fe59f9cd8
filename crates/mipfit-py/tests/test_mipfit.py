"""The Python package against the CLI: same bytes, same errors, nothing left behind.

Run by crates/mipfit-cli/tests/python_package.rs (which builds the wheel into a fresh venv
and passes MIPFIT_BIN, the `mipfit` binary, and MIPFIT_DATA, the shared data folder), or by
hand: MIPFIT_BIN=target/debug/mipfit pytest crates/mipfit-py/tests.
"""

import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import mipfit

DATA = Path(os.environ.get("MIPFIT_DATA", Path(__file__).parents[3] / "shared" / "data"))
PLANE = DATA / "gltf-sample-models" / "TwoSidedPlane" / "glTF"
NORMAL = PLANE / "TwoSidedPlane_Normal.png"
ROUGHNESS = PLANE / "TwoSidedPlane_MetallicRoughness.png"


def cli(*args):
    exe = os.environ.get("MIPFIT_BIN")
    if not exe:
        pytest.skip("MIPFIT_BIN is not set (the mipfit binary to compare with)")
    return subprocess.run([exe, "--quiet", *map(str, args)], capture_output=True, text=True)


def files(tmp, names):
    return {n: (tmp / n).read_bytes() for n in names}


def bumps(size=32, kind=np.uint8):
    """A normal map of bumps, encoded as `kind` (uint8/uint16) or float vectors."""
    y, x = np.mgrid[0:size, 0:size] / size * 2 * np.pi * 3
    n = np.dstack([0.4 * np.sin(x), 0.4 * np.cos(y), np.ones_like(x)])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    if kind is np.float32:
        return n.astype(np.float32)
    top = np.iinfo(kind).max
    return np.round((n * 0.5 + 0.5) * top).astype(kind)


def test_saved_chain_is_byte_identical_to_the_cli(tmp_path):
    r = cli("fit", NORMAL, "--brdf", "ggx", "--roughness-map", ROUGHNESS, "--map-channel", "g",
            "-o", tmp_path / "cli.ktx2")
    assert r.returncode == 0, r.stderr
    chain = mipfit.fit(str(NORMAL), brdf="ggx", roughness_map=str(ROUGHNESS), map_channel="g")
    written = chain.save(tmp_path / "py.ktx2")
    assert written == [str(tmp_path / "py.ktx2")]
    assert (tmp_path / "py.ktx2").read_bytes() == (tmp_path / "cli.ktx2").read_bytes()
    assert chain.info["brdf"] == "ggx" and chain.info["method"] == "fit"
    assert len(chain) == 9 and chain.size == (256, 256)


def test_export_writes_the_cli_engine_files(tmp_path):
    chain = mipfit.fit(bumps(32), brdf="ggx", roughness=0.4, lobe="aniso")
    chain.save(tmp_path / "c.ktx2")
    for fmt, ext, extra, kwargs in [
        ("ktx2", "ktx2", [], {}),
        ("ktx2-uastc", "ktx2", ["--zstd", "5"], {"zstd": 5}),
        ("dds", "dds", ["--bc7"], {"bc7": True}),
        ("png", "png", ["--bits", "16"], {"bits": 16}),
    ]:
        cli_dir, py_dir = tmp_path / f"cli-{fmt}", tmp_path / f"py-{fmt}"
        cli_dir.mkdir()
        py_dir.mkdir()
        r = cli("export", tmp_path / "c.ktx2", "--format", fmt, *extra,
                "-o", cli_dir / f"e.{ext}")
        assert r.returncode == 0, r.stderr
        written = chain.export(py_dir / f"e.{ext}", fmt, **kwargs)
        names = sorted(os.listdir(cli_dir))
        assert sorted(Path(w).name for w in written) == names, fmt
        assert any("aniso" in n for n in names) or fmt == "png", names
        assert files(py_dir, names) == files(cli_dir, names), fmt
    # Existing outputs are refused (and kept) unless force; misapplied options and a wrong
    # extension are invalid input, and write nothing.
    before = files(tmp_path / "py-dds", os.listdir(tmp_path / "py-dds"))
    with pytest.raises(mipfit.InvalidInputError, match="exists"):
        chain.export(tmp_path / "py-dds" / "e.dds", "dds")
    assert files(tmp_path / "py-dds", os.listdir(tmp_path / "py-dds")) == before
    chain.export(tmp_path / "py-dds" / "e.dds", "dds", force=True)
    with pytest.raises(mipfit.InvalidInputError, match="bc7= is for format dds"):
        chain.export(tmp_path / "x.ktx2", "ktx2", bc7=True)
    with pytest.raises(mipfit.InvalidInputError, match="writes .dds files"):
        chain.export(tmp_path / "x.png", "dds")
    with pytest.raises(mipfit.InvalidInputError, match="format"):
        chain.export(tmp_path / "x.ktx2", "astc")
    assert not list(tmp_path.glob("x*"))


def test_gltf_writes_the_cli_bytes_and_refuses_network_uris(tmp_path):
    src = PLANE / "TwoSidedPlane.gltf"
    r = cli("gltf", src, "--max-size", "64", "-o", tmp_path / "cli.glb")
    assert r.returncode == 0, r.stderr
    seen = []
    report = mipfit.gltf(src, tmp_path / "py.glb", max_size=64,
                         progress=lambda done, total: seen.append((done, total)))
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    assert report["materials_handled"] == 1 and report["textures_fitted"] == 1
    assert report["files_written"] == [str(tmp_path / "py.glb")]
    assert seen and seen[-1][0] == seen[-1][1] > 0
    # A .gltf output writes its files beside it, each named from indices, never from the input.
    report = mipfit.gltf(src, tmp_path / "sub.gltf", max_size=64, lobe="aniso")
    assert all(Path(f).parent == tmp_path for f in report["files_written"])
    with pytest.raises(mipfit.InvalidInputError, match="exists"):
        mipfit.gltf(src, tmp_path / "py.glb", max_size=64)
    # A network URI is refused before any work, and nothing is written.
    doc = tmp_path / "net" / "net.gltf"
    doc.parent.mkdir()
    doc.write_text('{"asset": {"version": "2.0"}, "images": [{"uri": "https://example.com/n.png"}],'
                   ' "textures": [{"source": 0}], "materials": [{"normalTexture": {"index": 0}}]}')
    with pytest.raises(mipfit.InvalidInputError, match="network URI"):
        mipfit.gltf(doc, tmp_path / "net" / "out.glb")
    assert sorted(os.listdir(doc.parent)) == ["net.gltf"]
    with pytest.raises(mipfit.InvalidInputError, match="glb or .gltf"):
        mipfit.gltf(src, tmp_path / "out.obj")


def test_baselines_and_eq3_are_byte_identical_to_the_cli(tmp_path):
    for args, kwargs in [
        (["--method", "vmf"], {"method": "vmf"}),
        (["--error", "eq3"], {"error": "eq3"}),
    ]:
        out = tmp_path / "cli.ktx2"
        r = cli("fit", NORMAL, "--brdf", "ggx", "--roughness", "0.3", *args, "-o", out, "--force")
        assert r.returncode == 0, r.stderr
        chain = mipfit.fit(NORMAL, roughness=0.3, **kwargs)
        chain.save(tmp_path / "py.ktx2", force=True)
        assert (tmp_path / "py.ktx2").read_bytes() == out.read_bytes(), kwargs
    with pytest.raises(mipfit.InvalidInputError, match="clean"):
        mipfit.fit(NORMAL, method="clean")  # a Blinn-Phong baseline only


def test_anisotropic_chain_is_byte_identical_to_the_cli_and_reads_back(tmp_path):
    r = cli("fit", NORMAL, "--brdf", "ggx", "--lobe", "aniso", "--roughness", "0.3",
            "-o", tmp_path / "cli.ktx2")
    assert r.returncode == 0, r.stderr
    chain = mipfit.fit(NORMAL, lobe="aniso", roughness=0.3)
    chain.save(tmp_path / "py.ktx2")
    for suffix in ["ktx2", "aniso.ktx2"]:
        assert (tmp_path / f"py.{suffix}").read_bytes() == (tmp_path / f"cli.{suffix}").read_bytes()
    back = mipfit.read_chain(tmp_path / "cli.ktx2")
    assert back.info["lobe"] == "aniso"
    for a, b in zip(chain.aniso, back.aniso):
        assert a.shape[2] == 3
        np.testing.assert_array_equal(a, b)
    for a, b in zip(chain.levels, back.levels):
        np.testing.assert_array_equal(a, b)


def test_eval_gives_the_cli_json(tmp_path):
    import json

    r = cli("fit", NORMAL, "--brdf", "ggx", "--roughness", "0.3", "-o", tmp_path / "c.ktx2")
    assert r.returncode == 0, r.stderr
    r = cli("eval", NORMAL, tmp_path / "c.ktx2", "--texels", "8", "--json")
    assert r.returncode == 0, r.stderr
    want = json.loads(r.stdout)
    got = mipfit.eval(str(NORMAL), str(tmp_path / "c.ktx2"), texels=8)
    assert got == want
    # A Chain object gives the same figures.
    chain = mipfit.read_chain(tmp_path / "c.ktx2")
    got = mipfit.eval(NORMAL, chain, texels=8)
    assert got["levels"] == want["levels"] and got["chain"] == "<chain>"
    assert got["levels"][1]["fit"]["mean_relative_error"] < got["levels"][1]["vmf"]["mean_relative_error"]


def test_eval_measures_images_and_refuses_another_map():
    n = bumps(32, np.uint8)
    chain = mipfit.fit(n, roughness=0.3)
    r = mipfit.eval(n, chain, image=True, texels=4)
    sampled = r["image"]["modes"]["sampled"]["float"]
    assert sampled["chain"]["rmse"] > 0
    assert set(sampled["baselines"]) == {"linear", "vmf", "toksvig", "vmf-half", "godot", "ea"}
    with pytest.raises(mipfit.InvalidInputError, match="not made from this map"):
        mipfit.eval(np.flip(n, axis=0).copy(), chain)


def test_batch_matches_the_cli_and_reruns_from_the_cache(tmp_path):
    import json

    manifest = tmp_path / "jobs.json"
    manifest.write_text(json.dumps({
        "defaults": {"brdf": "ggx"},
        "jobs": [
            {"normal": str(NORMAL), "name": "plane", "roughness_map": str(ROUGHNESS),
             "map_channel": "g"},
            {"normal": str(NORMAL), "name": "plane-aniso", "roughness": 0.3, "lobe": "aniso"},
            {"normal": str(tmp_path / "missing.png"), "name": "gone"},
        ],
    }))
    r = cli("batch", manifest, "-o", tmp_path / "cli")
    assert r.returncode == 5, r.stderr
    calls = []
    report = mipfit.batch(manifest, tmp_path / "py", jobs=2, progress=lambda d, n: calls.append((d, n)))
    assert calls[-1] == (3, 3)
    assert report["summary"] == {**report["summary"], "jobs": 3, "succeeded": 2, "failed": 1,
                                 "cache_hits": 0}
    assert "missing.png" in report["jobs"][2]["error"]
    for name in ["plane.ktx2", "plane-aniso.ktx2", "plane-aniso.aniso.ktx2"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    again = mipfit.batch(manifest, tmp_path / "py")
    assert again["summary"]["cache_hits"] == 2
    assert json.loads((tmp_path / "py" / "batch-report.json").read_text()) == again
    with pytest.raises(mipfit.InvalidInputError, match="not a JSON manifest"):
        bad = tmp_path / "bad.json"
        bad.write_text("{")
        mipfit.batch(bad, tmp_path / "bad")


def test_arrays_in_arrays_out():
    n8 = bumps(32, np.uint8)
    chain = mipfit.fit(n8, roughness=0.4)
    assert [lv.shape for lv in chain.levels] == [(32 >> i, 32 >> i, 4) for i in range(6)]
    assert all(lv.dtype == np.float32 for lv in chain.levels)
    # Unit normals; GGX stores α = ρ², and level 0 is the input's roughness.
    for lv in chain.levels:
        np.testing.assert_allclose(np.linalg.norm(lv[..., :3], axis=2), 1.0, atol=1e-5)
    np.testing.assert_allclose(chain.roughness[0], 0.4, atol=1e-6)
    np.testing.assert_allclose(chain.levels[0][..., 3], 0.16, atol=1e-6)
    # The bumps average out: coarse levels are rougher than the input, the last one much.
    assert chain.roughness[-1].item() > 0.5
    assert chain.aniso is None
    # uint16 and float encodings of the same normals give nearly the same chain.
    for kind in (np.uint16, np.float32):
        other = mipfit.fit(bumps(32, kind), roughness=0.4)
        np.testing.assert_allclose(other.roughness[-1], chain.roughness[-1], atol=0.01)
    # Two channels: z is reconstructed.
    two = mipfit.fit(bumps(32, np.float32)[..., :2], roughness=0.4)
    np.testing.assert_allclose(two.roughness[-1], chain.roughness[-1], atol=0.01)


def test_roughness_array_matches_constant_roughness():
    n = bumps(16, np.float32)
    a = mipfit.fit(n, roughness_map=np.full((16, 16), 0.5, np.float32))
    b = mipfit.fit(n, roughness=0.5)
    for x, y in zip(a.levels, b.levels):
        np.testing.assert_array_equal(x, y)


def test_threads_do_not_change_the_bytes(tmp_path):
    n = bumps(64, np.uint8)
    mipfit.fit(n, roughness=0.3, threads=1).save(tmp_path / "one.ktx2")
    mipfit.fit(n, roughness=0.3, threads=3).save(tmp_path / "three.ktx2")
    assert (tmp_path / "one.ktx2").read_bytes() == (tmp_path / "three.ktx2").read_bytes()


def test_progress_reaches_the_total_and_the_gil_is_released():
    calls = []
    ticks = []
    stop = threading.Event()

    def other_thread():
        while not stop.is_set():
            ticks.append(1)
            stop.wait(0.001)

    t = threading.Thread(target=other_thread)
    t.start()
    try:
        before = len(ticks)
        mipfit.fit(bumps(256, np.uint8), roughness=0.2, progress=lambda d, n: calls.append((d, n)))
        during = len(ticks) - before
    finally:
        stop.set()
        t.join()
    assert calls, "progress was never called"
    done, total = calls[-1]
    assert done == total > 0
    assert all(d <= n for d, n in calls)
    # Another Python thread ran while the fit did (it would not, were the GIL held).
    assert during > 5


def test_bad_input_raises_the_right_error_and_leaves_nothing(tmp_path):
    with pytest.raises(mipfit.MipfitIOError, match="missing.png"):
        mipfit.fit(tmp_path / "missing.png")
    bad = tmp_path / "corrupt.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot a png at all")
    with pytest.raises(mipfit.InvalidInputError, match="corrupt.png"):
        mipfit.fit(bad)
    with pytest.raises(mipfit.InvalidInputError, match="roughness"):
        mipfit.fit(bumps(), roughness=2.0)
    with pytest.raises(mipfit.InvalidInputError, match="brdf"):
        mipfit.fit(bumps(), brdf="phong")
    with pytest.raises(mipfit.InvalidInputError, match="shape"):
        mipfit.fit(np.zeros((4, 4), np.uint8))
    nan = bumps(8, np.float32)
    nan[2, 3] = np.nan
    with pytest.raises(mipfit.InvalidInputError, match=r"\(3, 2\)"):
        mipfit.fit(nan)
    assert mipfit.fit(nan, fix_invalid=True).levels[0][2, 3, 2] == 1.0
    # Refused before the work starts, from the header alone.
    with pytest.raises(mipfit.ResourceLimitError, match="memory"):
        mipfit.fit(NORMAL, max_memory=1 << 20)
    assert issubclass(mipfit.ResourceLimitError, mipfit.MipfitError)
    assert sorted(os.listdir(tmp_path)) == ["corrupt.png"]


def test_save_never_overwrites_and_never_leaves_a_partial_file(tmp_path):
    chain = mipfit.fit(bumps(), roughness=0.5)
    out = tmp_path / "chain.ktx2"
    out.write_bytes(b"precious")
    with pytest.raises(mipfit.InvalidInputError, match="exists"):
        chain.save(out)
    assert out.read_bytes() == b"precious"
    chain.save(out, force=True)
    assert mipfit.read_chain(out).size == (32, 32)
    # An unwritable directory: an I/O error, and no temporary file behind.
    with pytest.raises(mipfit.MipfitIOError):
        chain.save(tmp_path / "no" / "such" / "dir" / "c.ktx2")
    assert sorted(os.listdir(tmp_path)) == ["chain.ktx2"]
