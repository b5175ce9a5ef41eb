#!/usr/bin/env python3
"""Build results/report.md (and PNG plots, if matplotlib is there) from the
bench_learn logs that tools/run_experiments.sh wrote into RESULTS/raw/.

Each log holds LEARN lines (method, K, sizes, seconds, peak memory),
RESULT lines (method, K, test frames, errors in mm: scan-to-fit, posed true
surface to fit, personalized neutral shape to the true neutral surface) and
TRAIN lines (method, K, the training subjects' learned shapes and poses
against their true surfaces, mm).
"""
import os
import re
import sys


def parse(path):
    learn, results, train = {}, {}, {}
    kinds = {"LEARN": learn, "RESULT": results, "TRAIN": train}
    for line in open(path):
        kind = line.split(" ", 1)[0]
        if kind not in kinds:
            continue
        fields = dict(kv.split("=", 1) for kv in line.split()[1:])
        kinds[kind][fields["method"]] = fields
    return learn, results, train


def main(out):
    raw = os.path.join(out, "raw")
    runs = {}
    def natural(name):  # partial_K2 before partial_K10
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]

    for name in sorted(os.listdir(raw), key=natural):
        if name.endswith(".log"):
            runs[name[:-4]] = parse(os.path.join(raw, name))
    methods = ["template", "pca", "joint"]
    ks = sorted({int(m.group(1)) for n in runs for m in [re.match(r"partial_K(\d+)$", n)] if m})
    lines = ["# handshape experiments (synthetic data)", "",
             "Produced by `tools/run_experiments.sh` (bench/bench_learn). Held-out subjects are personalized",
             "from their first frames; errors in mm (mean). *posed*: the frame's true surface to the fitted",
             "surface; *neutral*: the personalized neutral shape V(beta) to the subject's true neutral",
             "surface (pose aside); *scan*: the scan's points to the fitted surface.", "",
             "K counts the mean: a learned model's shape is V(beta) = V_1 + sum_k>1 beta_k V_k with",
             "beta_1 = 1, so K = 1 is the learned mean shape alone, without even a size. The template",
             "baseline always has its global scale (the template and one size mode), which a learned",
             "model has only from K = 2 on: at K = 1 the template is ahead of both.", ""]

    def table(title, rows, key, part=1, cols=methods, level="##"):
        lines.append(level + " " + title)
        lines.append("")
        lines.append("| run | " + " | ".join(cols) + " |")
        lines.append("| --- |" + " --- |" * len(cols))
        for label, name in rows:
            if name not in runs:
                continue
            res = runs[name][part]
            cells = [("%.3f" % float(res[m][key])) if m in res else "-" for m in cols]
            lines.append("| %s | %s |" % (label, " | ".join(cells)))
        lines.append("")

    for data, title in (("partial", "partial, noisy depth scans"), ("complete", "complete, clean scans")):
        rows = [("K = %d" % k, "%s_K%d" % (data, k)) for k in ks]
        table("Error vs K, %s: posed true surface" % title, rows, "posed_mean")
        table("Error vs K, %s: neutral shape" % title, rows, "neutral_mean")
    if any(r[2] for r in runs.values()):
        lines.append("## Training subjects: the learned models' own shapes and poses")
        lines.append("")
        lines.append("What the learned models make of the subjects they were learned from, whose scans they "
                     "saw in part: each training subject's learned shape V(beta_s) against its true neutral "
                     "surface, and each training frame posed with its learned theta_f against its true, "
                     "complete surface. No fit: beta and theta are learning's own.")
        lines.append("")
        for data, title in (("partial", "partial, noisy depth scans"), ("complete", "complete, clean scans")):
            rows = [("K = %d" % k, "%s_K%d" % (data, k)) for k in ks]
            table("%s: neutral shape" % title.capitalize(), rows, "neutral_mean", 2, ["pca", "joint"], "###")
            table("%s: posed true surface" % title.capitalize(), rows, "posed_mean", 2, ["pca", "joint"], "###")
    if ks:
        # the K of the frames / noise runs (HS_EXP_K): the one they are named with
        named = sorted({int(m.group(1)) for n in runs for m in [re.match(r"partial_K(\d+)_frames1$", n)] if m})
        k4 = named[0] if named else (ks[1] if len(ks) > 1 else ks[0])
        rows = [("%d frame%s" % (t, "s" if t > 1 else ""), n) for t, n in
                ((1, "partial_K%d_frames1" % k4), (2, "partial_K%d" % k4), (5, "partial_K%d_frames5" % k4))]
        table("Personalization from 1, 2 and 5 frames (K = %d, partial): neutral shape" % k4, rows, "neutral_mean")
        table("Personalization from 1, 2 and 5 frames (K = %d, partial): posed true surface" % k4, rows, "posed_mean")
        rows = [("default", "partial_K%d" % k4), ("sensor noise x2", "partial_K%d_noise2" % k4),
                ("keypoint noise 20 mm", "partial_K%d_kpnoise20" % k4),
                ("keypoint outliers 20 %", "partial_K%d_kpoutliers20" % k4)]
        table("Robustness (K = %d, partial): posed true surface" % k4, rows, "posed_mean")
        table("Robustness (K = %d, partial): neutral shape" % k4, rows, "neutral_mean")
        oracle = dict(runs.get("partial_K%d_oracle" % k4, ({}, {}, {}))[1])
        joint_span = runs.get("partial_K%d_oracle_joint" % k4, ({}, {}, {}))[1]
        if "beta*" in joint_span:
            oracle["joint beta*"] = joint_span["beta*"]
        fitted = runs.get("partial_K%d" % k4, ({}, {}, {}))[1]
        if "joint" in fitted:
            oracle["joint"] = fitted["joint"]
        whole = runs.get("complete_K%d_on_partial" % k4, ({}, {}, {}))[1]
        for m in ("pca", "joint"):
            if m in whole:
                oracle["whole " + m] = whole[m]
        for m, res in runs.get("partial_K%d_population" % k4, ({}, {}, {}))[1].items():
            if m.startswith("population"):
                oracle["population"] = res
        if "oracle" in oracle:
            lines.append("## What bounds the comparison (K = %d, partial, 2 frames)" % k4)
            lines.append("")
            lines.append("Every row is fitted to the same held-out frames in the same way; only the shape model "
                         "differs. `beta*`: the model with each subject's beta from its fit to 6 clean, "
                         "complete frames, held; *own shape*: each subject's own neutral mesh and skeleton "
                         "(completed from those frames), with the PCA model's pose prior. *Learned from the "
                         "test subjects*: the PCA baseline and the joint fit with the same K, learned from "
                         "those same complete, clean frames of all the test subjects, then fitted like the "
                         "others: what a K-component model could reach if it had been learned from the very "
                         "subjects it is tested on. *Learned from complete, clean scans*: the complete runs' "
                         "models (the same training subjects, seen whole and without noise), fitted to these "
                         "partial test frames: what learning from partial, noisy scans costs. *PCA of other "
                         "subjects' own shapes*: as many other subjects as the training set, each completed "
                         "from 6 clean, complete frames, and their PCA. What the last row leaves is the error "
                         "of poses from two partial views, which no shape model removes.")
            lines.append("")
            lines.append("| shape model | posed | neutral | posed, ahead of the PCA baseline |")
            lines.append("| --- | --- | --- | --- |")
            base = float(oracle["pca"]["posed_mean"]) if "pca" in oracle else None
            for label, m in (("PCA baseline, beta fitted", "pca"), ("joint fit, beta fitted", "joint"),
                             ("PCA span, `beta*`", "beta*"), ("joint span, `beta*`", "joint beta*"),
                             ("PCA learned from complete, clean scans of the training subjects", "whole pca"),
                             ("joint fit learned from complete, clean scans of the training subjects",
                              "whole joint"),
                             ("PCA of other subjects' own shapes, as many as the training set", "population"),
                             ("PCA learned from the test subjects, beta fitted", "testset_pca"),
                             ("joint fit learned from the test subjects, beta fitted", "testset_joint"),
                             ("own shape (oracle)", "oracle")):
                if m in oracle:
                    posed = float(oracle[m]["posed_mean"])
                    ahead = "%.1f %%" % (100 * (base - posed) / base) if base and m != "pca" else "–"
                    lines.append("| %s | %.3f | %.3f | %s |" % (label, posed, float(oracle[m]["neutral_mean"]),
                                                                 ahead))
            lines.append("")
    lines.append("## Learning time and memory (joint fit)")
    lines.append("")
    lines.append("| run | subjects | frames | points | seconds | peak MiB |")
    lines.append("| --- | --- | --- | --- | --- | --- |")
    for name, (learn, _res, _train) in runs.items():
        if "joint" in learn:
            j = learn["joint"]
            lines.append("| %s | %s | %s | %s | %s | %s |" % (name, j["subjects"], j["frames"], j["points"],
                                                             j["seconds"], j["peak_mib"]))
    lines.append("")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for ax, data in zip(axes, ("partial", "complete")):
            for m in methods:
                xs, ys = [], []
                for k in ks:
                    res = runs.get("%s_K%d" % (data, k), ({}, {}, {}))[1]
                    if m in res:
                        xs.append(k)
                        ys.append(float(res[m]["posed_mean"]))
                ax.plot(xs, ys, marker="o", label=m)
            ax.set_title("%s scans" % data)
            ax.set_xlabel("K")
            ax.set_ylabel("true surface to fit, mean (mm)")
            ax.grid(True, alpha=0.3)
            ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out, "error_vs_K.png"), dpi=100)
        lines.append("![error vs K](error_vs_K.png)")
        lines.append("")
    except ImportError:
        lines.append("(matplotlib is not installed: no plots)")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results")
