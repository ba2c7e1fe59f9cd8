#!/usr/bin/env python3
"""Turns the raw measurements of benches/fit_bench.sh into one table (stdout) and, when given
OUT_BASE, OUT_BASE.md and OUT_BASE.json. Reads its inputs from BENCH_* environment variables
set by the script. Standard library only."""
import json
import os
import statistics
import sys

E = os.environ


def load_meas(path):
    rows = []
    with open(path) as f:
        for line in f:
            name, wall, rss, rc = line.rstrip("\n").split("\t")
            rows.append({"name": name, "wall_s": float(wall), "rss_kb": int(rss or 0), "rc": int(rc)})
    return rows


def samples(meas, prefix):
    return [m for m in meas if (m["name"] == prefix or m["name"].startswith(prefix + "#")) and m["rc"] == 0]


def med(xs):
    return statistics.median(xs) if xs else None


def work_texels(per_level):
    return sum(l["width"] * l["height"] for l in per_level)


def fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def fmt_ratio(v):
    return "n/a" if v is None else (format(v, ".1f") if v < 10 else format(v, ".0f")) + "×"


def ratio(a, b):
    return a / b if a is not None and b else None


def main():
    out_base = sys.argv[1] if len(sys.argv) > 1 else ""
    meas = load_meas(E["BENCH_MEAS"])
    scratch = E["BENCH_SCRATCH"]

    def read_json(p):
        try:
            with open(p) as f:
                return json.load(f)
        except (OSError, ValueError):
            return None

    ref = read_json(os.path.join(scratch, "ref.json"))
    cropfit = read_json(os.path.join(scratch, "cropfit.json"))
    ref_work = work_texels(ref["per_level"]) if ref else None
    ref_spt = ref["seconds"] / ref_work if ref and ref_work else None
    cropfit_spt = cropfit["seconds"] / work_texels(cropfit["per_level"]) if cropfit else None
    ref_wall = med([m["wall_s"] for m in samples(meas, "ref")])

    brdfs = E.get("BENCH_BRDFS", "blinn-phong").split()
    rows = []  # one per (size, lobe model); a skipped size is one row without "brdf"
    with open(E["BENCH_SIZES"]) as f:
        for line in f:
            n, msrc, status = line.rstrip("\n").split("\t")
            n = int(n)
            if status != "ran":
                rows.append({"size": n, "status": status, "map": msrc})
                continue
            toks = samples(meas, "toksvig%d" % n)
            fils = samples(meas, "filament%d" % n)
            for c in brdfs:
                name = "fit-%s-%d" % (c, n)
                row = {"size": n, "brdf": c, "status": status, "map": msrc}
                fits = samples(meas, name)
                jsons = [read_json(os.path.join(scratch, "%s.%d.json" % (name, r)))
                         for r in range(1, int(E.get("BENCH_ROUNDS", "1")) + 1)]
                jsons = [j for j in jsons if j]
                j0 = jsons[0] if jsons else None
                work = work_texels(j0["per_level"]) if j0 else None
                core = med([j["seconds"] for j in jsons])
                row.update({
                    "fit_wall_s": med([m["wall_s"] for m in fits]),
                    "fit_core_s": core,
                    "toksvig_wall_s": med([m["wall_s"] for m in toks]),
                    "filament_wall_s": med([m["wall_s"] for m in fils]),
                    "fit_peak_rss_mb": max([m["rss_kb"] for m in fits], default=0) / 1024 or None,
                    "toksvig_peak_rss_mb": max([m["rss_kb"] for m in toks], default=0) / 1024 or None,
                    "filament_peak_rss_mb": max([m["rss_kb"] for m in fils], default=0) / 1024 or None,
                    "work_texels": work,
                    "levels": j0["levels"] if j0 else None,
                    "per_level": j0["per_level"] if j0 else None,
                    "aniso_per_level": j0.get("aniso_per_level") if j0 else None,
                    "samples": {
                        "fit_wall_s": [m["wall_s"] for m in fits],
                        "fit_core_s": [j["seconds"] for j in jsons],
                        "toksvig_wall_s": [m["wall_s"] for m in toks],
                        "filament_wall_s": [m["wall_s"] for m in fils],
                    },
                    "failed_runs": [m["name"] for m in meas if m["rc"] != 0
                                    and any(m["name"].startswith(p + "#") for p in (name, "toksvig%d" % n, "filament%d" % n))],
                })
                row["fit_over_filament"] = ratio(row["fit_wall_s"], row["filament_wall_s"])
                row["fit_over_toksvig"] = ratio(row["fit_wall_s"], row["toksvig_wall_s"])
                # The reference (patent-literal) fit is Blinn-Phong's.
                ref_row = c == "blinn-phong" and ref_spt and work
                row["reference_extrapolated_s"] = ref_spt * work if ref_row else None
                row["reference_over_fit"] = ratio(row["reference_extrapolated_s"], core)
                row["fit_texels_per_s"] = work / core if work and core else None
                rows.append(row)

    meta = {
        "host": E.get("BENCH_HOST"), "date_utc": E.get("BENCH_STAMP"),
        "git_commit": E.get("BENCH_COMMIT"), "tracked_files_modified": int(E.get("BENCH_DIRTY", "0")),
        "nproc": int(E.get("BENCH_NPROC", "0")), "cpu_model": E.get("BENCH_CPU"),
        "loadavg_at_end": E.get("BENCH_LOAD"), "niceness": E.get("BENCH_NICE"),
        "mipfit_version": E.get("BENCH_MIPFIT_VERSION"), "rustc": E.get("BENCH_RUSTC"),
        "args": E.get("BENCH_ARGS"), "brdfs": brdfs, "rounds": int(E.get("BENCH_ROUNDS", "1")),
        "quick_reps": int(E.get("BENCH_QUICK_REPS", "1")),
        "filament": E.get("BENCH_FILAMENT_NOTE"), "filament_roughness": float(E.get("BENCH_RHO", "0")),
        "reference": {
            "crop": int(E.get("BENCH_REF_CROP", "64")), "crop_map": E.get("BENCH_CROP_SOURCE"),
            "core_s": ref["seconds"] if ref else None, "wall_s": ref_wall,
            "work_texels": ref_work, "s_per_texel": ref_spt,
            "fit_on_crop_core_s": cropfit["seconds"] if cropfit else None,
            "fit_on_crop_s_per_texel": cropfit_spt,
            "reference_over_fit_on_crop": ratio(ref_spt, cropfit_spt),
        },
    }

    head = ["size", "lobe", "fit s", "fit core s", "toksvig s", "filament s", "fit/filament", "fit/toksvig",
            "ref extrap s", "ref/fit", "fit RSS MB", "fit texels/s"]
    table = []
    for r in rows:
        if r["status"] != "ran":
            table.append(["%d²" % r["size"], "skipped"] + [""] * (len(head) - 2))
            continue
        table.append([
            "%d²" % r["size"], r["brdf"], fmt(r["fit_wall_s"], ".2f"), fmt(r["fit_core_s"], ".2f"),
            fmt(r["toksvig_wall_s"], ".3f"), fmt(r["filament_wall_s"], ".3f"),
            fmt_ratio(r["fit_over_filament"]),
            fmt_ratio(r["fit_over_toksvig"]),
            fmt(r["reference_extrapolated_s"], ".0f"),
            fmt_ratio(r["reference_over_fit"]),
            fmt(r["fit_peak_rss_mb"], ".0f"), fmt(r["fit_texels_per_s"], ".0f"),
        ])

    def md_table(h, body):
        s = "| " + " | ".join(h) + " |\n|" + "|".join("---" for _ in h) + "|\n"
        return s + "".join("| " + " | ".join(c) + " |\n" for c in body)

    lines = []
    lines.append("# mipfit fit benchmark, %s, %s\n" % (meta["host"], meta["date_utc"]))
    lines.append("- commit `%s` (%d tracked files modified in the work tree), %s, %s"
                 % (meta["git_commit"], meta["tracked_files_modified"], meta["mipfit_version"], meta["rustc"]))
    lines.append("- %d CPUs (`nproc`), CPU model: %s; load average at the end %s; niceness %s"
                 % (meta["nproc"], meta["cpu_model"], meta["loadavg_at_end"], meta["niceness"]))
    lines.append("- sizes asked: %s; fits: %s; %d interleaved round(s) per size, closed-form tools %d runs per round; medians"
                 % (meta["args"], ", ".join(brdfs), meta["rounds"], meta["quick_reps"]))
    lines.append("- Filament: %s" % meta["filament"])
    maps = sorted({r["map"] for r in rows if r["status"] == "ran"})
    for m in maps:
        lines.append("- map: %s" % m)
    rf = meta["reference"]
    if not ref:
        lines.append("- reference: %s" % ("not run (MIPFIT_BENCH_REF_CROP=0)" if rf["crop"] == 0 else "failed (see stderr)"))
    else:
        lines.append("- reference: `fit --reference` on a %d² crop (%s): %s s core (%s s wall) for %s texels of levels ≥ 1 = %s s/texel; "
                     "the default fit on the same crop: %s s/texel (reference/fit on the crop: %s)"
                     % (rf["crop"], rf["crop_map"], fmt(rf["core_s"], ".2f"), fmt(rf["wall_s"], ".2f"), rf["work_texels"],
                        fmt(rf["s_per_texel"], ".3e"), fmt(rf["fit_on_crop_s_per_texel"], ".3e"),
                        fmt_ratio(rf["reference_over_fit_on_crop"])))
    lines.append("")
    lines.append("Columns: *fit s*, *toksvig s*, *filament s* are wall times of the whole command (decode, build, write; "
                 "`mipfit --quiet fit MAP -o OUT.ktx2 --force --json` with, per *lobe*, nothing (blinn-phong), `--brdf ggx` (ggx) or "
                 "`--brdf ggx --lobe aniso` (ggx-aniso); `--method toksvig` (Blinn-Phong's closed form) for *toksvig s*, "
                 "`roughness-prefilter -r %s MAP OUT.png`); *fit core s* is the JSON `seconds` (chain build only); "
                 "fit/filament and fit/toksvig are wall-time ratios; *ref extrap s* = reference s/texel × texels of levels ≥ 1; "
                 "ref/fit = ref extrap s / fit core s; *fit texels/s* = texels of levels ≥ 1 / fit core s; RSS is GNU time's %%M."
                 % E.get("BENCH_RHO"))
    lines.append("")
    lines.append(md_table(head, table))
    for r in rows:
        if r["status"] != "ran":
            lines.append("- %d²: %s" % (r["size"], r["status"]))
    # Targets (issue 11), each stated as met, NOT met or not measured.
    lines.append("\n## Targets\n")
    by = {(r["size"], r["brdf"]): r for r in rows if r["status"] == "ran"}
    # Issue 11: 1024² within 25× Filament for Blinn-Phong and GGX, anisotropic GGX "at most 2× that".
    for c, limit in (("blinn-phong", 25), ("ggx", 25), ("ggx-aniso", 50)):
        r = by.get((1024, c))
        if r and r["fit_over_filament"]:
            lines.append("- 1024² %s fit ≤ %d× Filament: measured %.0f× → %s"
                         % (c, limit, r["fit_over_filament"], "met" if r["fit_over_filament"] <= limit else "NOT met"))
        else:
            lines.append("- 1024² %s fit ≤ %d× Filament: not measured in this run" % (c, limit))
    # Issue 10: "anisotropic fits add at most 2× to the fit time".
    for n in sorted({k[0] for k in by}):
        iso, aniso = by.get((n, "ggx")), by.get((n, "ggx-aniso"))
        if iso and aniso and iso["fit_wall_s"] and aniso["fit_wall_s"]:
            q = aniso["fit_wall_s"] / iso["fit_wall_s"]
            lines.append("- %d² anisotropic GGX ≤ 2× isotropic GGX: measured %.2f× → %s" % (n, q, "met" if q <= 2 else "NOT met"))
    r4k = by.get((4096, "ggx"))
    if r4k:
        fr = r4k["fit_over_filament"]
        ok = r4k["fit_wall_s"] <= 60 or (fr is not None and fr <= 30)
        lines.append("- 4096² GGX fit ≤ 60 s or ≤ 30× Filament: measured %.1f s, %s → %s"
                     % (r4k["fit_wall_s"], fmt_ratio(fr), "met" if ok else "NOT met"))
    else:
        lines.append("- 4096² GGX fit ≤ 60 s or ≤ 30× Filament: not measured in this run")
    for n in sorted({k[0] for k in by}):
        rss = max(r["fit_peak_rss_mb"] or 0 for k, r in by.items() if k[0] == n)
        lines.append("- %d² peak RSS ≤ 2 GB (largest over the fits): measured %.0f MB → %s"
                     % (n, rss, "met" if rss <= 2048 else "NOT met"))
    if not any(n >= 8192 for n, _ in by):
        lines.append("- 8192² and 16384² within 2 GB: not measured in this run")
    # Per-level tables.
    for r in rows:
        if r["status"] != "ran" or not r["per_level"]:
            continue
        lines.append("\n## Per level, %d², %s (from `--json`; it has no per-level time)\n" % (r["size"], r["brdf"]))
        ph = ["level", "size", "texels", "share of work", "mean e", "max e", "mean e/∫T²", "max e/∫T²", "iters", "not conv.", "table"]
        body = []
        for l in r["per_level"]:
            t = l["width"] * l["height"]
            body.append([str(l["level"]), "%dx%d" % (l["width"], l["height"]), str(t), "%.1f%%" % (100.0 * t / r["work_texels"]),
                         "%.3g" % l["mean_error"], "%.3g" % l["max_error"], "%.4f" % l["mean_relative_error"],
                         "%.4f" % l["max_relative_error"], "%.1f" % l["mean_iterations"], str(l["not_converged"]),
                         str(l["table_entries"])])
        lines.append(md_table(ph, body))
        if r.get("aniso_per_level"):
            lines.append("The anisotropic pass (`aniso_per_level`), on top of the isotropic fit above:\n")
            ah = ["level", "mean e/∫T² iso", "mean e/∫T² aniso", "anisotropic texels", "mean evaluations", "seconds"]
            lines.append(md_table(ah, [[str(l["level"]), "%.4f" % l["mean_relative_error_iso"],
                                        "%.4f" % l["mean_relative_error"], "%.1f%%" % (100 * l["anisotropic_fraction"]),
                                        "%.1f" % l["mean_evaluations"], "%.2f" % l["seconds"]]
                                       for l in r["aniso_per_level"]]))
    md = "\n".join(lines) + "\n"

    sys.stdout.write(md)
    if out_base:
        with open(out_base + ".md", "w") as f:
            f.write(md)
        with open(out_base + ".json", "w") as f:
            json.dump({"meta": meta, "sizes": rows}, f, indent=1, sort_keys=True)
            f.write("\n")
        sys.stderr.write("[fit_bench] wrote %s.md and %s.json\n" % (out_base, out_base))


if __name__ == "__main__":
    main()
