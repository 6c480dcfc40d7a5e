#!/usr/bin/env python3
"""Turns the render quality benchmark JSON (tests/bench/render/quality_bench.cpp) into plots.

Usage: plot_bench.py QUALITY.json [--out-dir DIR] [--text]

With matplotlib installed it writes PNG plots into DIR (default: next to the JSON):
  <name>_sample_distance.png   render ms against PSNR per sample distance (DVR, MIP)
  <name>_resolution_scale.png  render ms against PSNR per interactive resolution scale
  <name>_jpeg.png              bytes against PSNR per JPEG quality (4:2:0, 4:4:4)
The VTK comparison JSON (tests/bench/render/vtk_compare.py) works too:
  <name>_vtk.png               CPU ms against PSNR per sample distance, fluocast and VTK
Without matplotlib (or with --text) it prints the same series as text tables. Only the Python
standard library is required.
"""
import json
import os
import sys


def series(rows, group_key, x_key, y_key, label_key):
    groups = {}
    for row in rows:
        if x_key in row and y_key in row:  # fluocast-only rows of the VTK comparison have no VTK figures
            groups.setdefault(row[group_key], []).append((row[x_key], row[y_key], row[label_key]))
    return groups


def text_table(title, rows, columns):
    print(f"\n{title}")
    widths = [max(len(c), *(len(f"{r.get(c, '')}") for r in rows)) for c in columns]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    for r in rows:
        print("  ".join(f"{r.get(c, '')}".ljust(w) for c, w in zip(columns, widths)))


def print_vtk_tables(data):
    text_table(f"fluocast vs VTK {data.get('vtk_version', '?')} ({data.get('error', '')})", data.get("results", []),
               ["mode", "sample_distance_voxels", "fluocast_ms_median", "fluocast_cpu_ms_median", "fluocast_psnr_db",
                "vtk_ms_median", "vtk_cpu_ms_median", "vtk_psnr_db", "cpu_speedup"])
    text_table("equal or lower error (fastest fluocast row at >= the VTK row's PSNR)",
               data.get("equal_or_lower_error", []),
               ["mode", "vtk_sample_distance_voxels", "vtk_psnr_db", "vtk_cpu_ms_median",
                "fluocast_sample_distance_voxels", "fluocast_psnr_db", "fluocast_cpu_ms_median", "cpu_speedup"])


def plot_vtk(data, out_dir, name):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for renderer in ("fluocast", "vtk"):
        for mode, points in series(data.get("results", []), "mode", f"{renderer}_cpu_ms_median", f"{renderer}_psnr_db",
                                   "sample_distance_voxels").items():
            ax.plot([p[0] for p in points], [p[1] for p in points], marker="o" if renderer == "fluocast" else "s",
                    label=f"{renderer} {mode}")
            for px, py, lab in points:
                ax.annotate(f"{lab:g}", (px, py), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("CPU ms / frame (log)")
    ax.set_ylabel("PSNR (dB)")
    ax.set_title(f"fluocast vs VTK {data.get('vtk_version', '?')} ({data.get('gpu', {}).get('renderer', '?')})",
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    path = os.path.join(out_dir, f"{name}_vtk.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def print_tables(data):
    text_table("sample distance (PSNR against a 1/16-voxel reference)", data.get("sample_distance", []),
               ["mode", "sample_distance_voxels", "render_ms", "psnr_db", "max_abs"])
    text_table("resolution scale (upscaled to full size, same reference)", data.get("resolution_scale", []),
               ["mode", "scale", "pixels", "render_ms", "psnr_db"])
    text_table("JPEG", data.get("jpeg", []), ["subsampling", "quality", "bytes", "encode_ms", "psnr_db"])
    text_table("empty-space skipping", data.get("empty_space_skipping", []),
               ["mode", "ms_with_skipping", "ms_without", "speedup", "identical"])
    if "skips" in data:
        text_table("skips", [data["skips"]], list(data["skips"].keys()))
    if data.get("views"):
        text_table("views in one frame (full casts)", data["views"], ["layout", "views", "full_frame_ms"])
    if "quad_one_view_moved_ms" in data:
        print(f"quad, one view's camera moved: {data['quad_one_view_moved_ms']} ms")


def plot(data, out_dir, name):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    specs = [
        ("sample_distance", "mode", "render_ms", "psnr_db", "sample_distance_voxels", "render ms / frame", "step {} vox"),
        ("resolution_scale", "mode", "render_ms", "psnr_db", "scale", "render ms / frame", "scale {}"),
        ("jpeg", "subsampling", "bytes", "psnr_db", "quality", "bytes / frame", "q{}"),
    ]
    for key, group, x, y, label, xlabel, fmt in specs:
        rows = data.get(key)
        if not rows:
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        for name_, points in series(rows, group, x, y, label).items():
            xs = [p[0] for p in points]
            ys = [p[1] for p in points]
            ax.plot(xs, ys, marker="o", label=str(name_))
            for px, py, lab in points:
                ax.annotate(fmt.format(lab), (px, py), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("PSNR (dB)")
        ax.set_title(f"{key.replace('_', ' ')} ({data.get('gpu', {}).get('renderer', '?')})", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend()
        path = os.path.join(out_dir, f"{name}_{key}.png")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def main(argv):
    args = [a for a in argv[1:]]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if args else 2
    path = args[0]
    out_dir = os.path.dirname(os.path.abspath(path))
    text = "--text" in args
    if "--out-dir" in args:
        i = args.index("--out-dir")
        if i + 1 >= len(args):
            print("plot_bench.py: --out-dir needs a folder", file=sys.stderr)
            return 2
        out_dir = args[i + 1]
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        print(f"plot_bench.py: cannot read {path}: {e}", file=sys.stderr)
        return 1
    if not text:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            text = True
            print("plot_bench.py: matplotlib is not installed; printing tables", file=sys.stderr)
    is_vtk = "vtk_version" in data
    if text:
        (print_vtk_tables if is_vtk else print_tables)(data)
        return 0
    os.makedirs(out_dir, exist_ok=True)
    for p in (plot_vtk if is_vtk else plot)(data, out_dir, os.path.splitext(os.path.basename(path))[0]):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
