#!/usr/bin/env python3
"""fluocast against VTK's vtkGPUVolumeRayCastMapper on the same machine (issue #4 point 12).

For each mode (DVR, MIP) and sample distance, vtk_compare_fluocast (C++) times fluocast over N frames
of a slowly orbiting orthographic camera, renders the double-precision CPU twin at a fine step (one
reference for the whole sweep, by default 1/16 voxel = 1/8 of the default step) for a few poses, and writes the volume, the camera poses and the transfer function
(a linear ramp of t over the saturation offsets; opacity t corrected per step against one voxel of
the finest axis, emission t; MIP of t). This script renders the same volume, image size, sample
distance, transfer function and camera poses with VTK, times it the same way (wall time of Render()
plus the RGBA8 readback, after a warm-up frame), and scores both images against the reference
(PSNR on RGB, 8-bit). JSON out: both times, both errors, the speed-up at equal sample distance, and
for each VTK row the fastest fluocast row at equal or lower error (the issue's goal: 2x). fluocast
also runs alone at --fluocast-only-distances: its step is as free a setting as VTK's, and being
more accurate per step it reaches VTK's error at coarser steps than the shared ones. One reference
per mode: later runs of the sweep read the first run's references (--reference-from). With --rounds R
each step is timed R times, fluocast then VTK in turn, and each renderer's figure is the least of its
per-round medians (all rounds are in the JSON): on a shared machine a burst of other load slows a
whole run, which a median over its frames does not remove.

VTK renders headless through an EGL surfaceless context made current before VTK's generic render
window is created. Debian's VTK 9.1 initializes GL through GLEW built for GLX, whose glewInit fails
after loading every GL entry point because there is no GLX display; the small shim library
(--glew-shim, vtk_glew_shim.c) is loaded first with RTLD_GLOBAL and maps that one error to success.

Exit code 77 (ctest: skipped) when VTK, the shim or EGL is not available.
"""
import argparse
import ctypes
import json
import os
import struct
import subprocess
import sys
import time
import zlib

SKIP = 77
# Below this PSNR against the reference an image is not a rendering of the scene at all (a blank or
# garbage frame, e.g. VTK without a working GL context): the run fails instead of recording it.
SANE_PSNR_DB = 20.0


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--fluocast-tool", required=True, help="path of vtk_compare_fluocast")
    p.add_argument("--glew-shim", required=True, help="path of the vtk_glew_shim library")
    p.add_argument("--work-dir", required=True, help="folder for the volume, images and PNGs")
    p.add_argument("--out", required=True, help="JSON result file")
    p.add_argument("--modes", default="dvr,mip")
    p.add_argument("--sample-distances", default="0.5,1", help="voxels, comma separated: both renderers")
    p.add_argument("--fluocast-only-distances", default="0.75,1.25,1.5,2,2.5",
                   help="voxels, comma separated: fluocast alone, so that each VTK row finds its cheapest "
                        "fluocast setting at equal or lower error (fluocast is more accurate per step)")
    p.add_argument("--reference-distance", type=float, default=0.0625,
                   help="voxels; one reference for the whole sweep (default 1/8 of the default 0.5 step)")
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--frames", type=int, default=5)
    p.add_argument("--rounds", type=int, default=1,
                   help="timing rounds per step, fluocast then VTK in each; a renderer's time is the least of "
                        "its per-round medians, so a burst of other load on a shared machine (which slows "
                        "whole runs, not single frames) does not decide the comparison")
    p.add_argument("--references", type=int, default=2)
    p.add_argument("--demo-dims", default="64x64x16")
    return p.parse_args()


class EglSurfaceless:
    """An OpenGL 4.5 core context on Mesa's surfaceless platform, current on this thread."""

    PLATFORM_SURFACELESS_MESA = 0x31DD
    OPENGL_API = 0x30A2

    def __init__(self):
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
        if not address:
            raise RuntimeError("eglGetPlatformDisplayEXT missing")
        get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(address)
        self.display = get_display(self.PLATFORM_SURFACELESS_MESA, None, None)
        egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        if not self.display or not egl.eglInitialize(self.display, None, None):
            raise RuntimeError("eglInitialize(surfaceless) failed")
        if not egl.eglBindAPI(self.OPENGL_API):
            raise RuntimeError("eglBindAPI(OpenGL) failed")
        # EGL_CONTEXT_MAJOR_VERSION 4, MINOR 5, core profile; no config (EGL_KHR_no_config_context).
        attribs = (ctypes.c_int * 7)(0x3098, 4, 0x30FB, 5, 0x30FD, 1, 0x3038)
        egl.eglCreateContext.restype = ctypes.c_void_p
        egl.eglCreateContext.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self.context = egl.eglCreateContext(self.display, None, None, attribs)
        if not self.context:
            raise RuntimeError("eglCreateContext(OpenGL 4.5 core) failed")
        egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
        if not egl.eglMakeCurrent(self.display, None, None, self.context):
            raise RuntimeError("eglMakeCurrent failed")
        self.egl = egl


def psnr_db(a, b):
    """PSNR on RGB (alpha ignored) of two RGBA8 images, 8-bit units; 999 when identical."""
    import numpy as np

    d = a.reshape(-1, 4)[:, :3].astype(np.float64) - b.reshape(-1, 4)[:, :3].astype(np.float64)
    mse = float(np.mean(d * d))
    return 999.0 if mse == 0.0 else 10.0 * np.log10(255.0 * 255.0 / mse)


def write_png(path, rgba, width, height):
    """RGB PNG of a bottom-up RGBA8 image (zlib only, no imaging library needed)."""
    rows = rgba.reshape(height, width, 4)[::-1, :, :3]
    raw = b"".join(b"\0" + rows[y].tobytes() for y in range(height))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


class VtkRenderer:
    def __init__(self, vtk, numpy_support, width, height):
        self.vtk = vtk
        self.ns = numpy_support
        self.width = width
        self.height = height
        self.window = vtk.vtkGenericOpenGLRenderWindow()
        self.window.SetSize(width, height)
        self.window.SetMultiSamples(0)
        self.window.SetReadyForRendering(True)
        self.window.SetIsCurrent(True)  # the EGL context made current before
        self.window.SetFrameBlitModeToNoBlit()  # no default framebuffer on a surfaceless context
        self.window.SetOffScreenRendering(True)
        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(0.0, 0.0, 0.0)
        self.window.AddRenderer(self.renderer)
        self.volume = None

    def set_volume(self, meta, voxels, mode, sample_distance_um):
        vtk = self.vtk
        dims = meta["volume"]["dims"]
        spacing = meta["volume"]["spacing_um"]
        image = vtk.vtkImageData()
        image.SetDimensions(*dims)
        image.SetSpacing(*spacing)
        # fluocast's box is centred at the origin and voxel centres sit half a voxel inside it.
        image.SetOrigin(*[-0.5 * n * s + 0.5 * s for n, s in zip(dims, spacing)])
        array = self.ns.numpy_to_vtk(voxels, deep=True, array_type=vtk.VTK_UNSIGNED_SHORT)
        image.GetPointData().SetScalars(array)

        data_max = meta["volume"]["data_max"]  # x = raw / max (SPEC §1 scale)
        lo = meta["ramp"]["offset_low"] * data_max
        hi = meta["ramp"]["offset_high"] * data_max
        color = vtk.vtkColorTransferFunction()
        opacity = vtk.vtkPiecewiseFunction()
        opacity.AddPoint(lo, 0.0)
        opacity.AddPoint(hi, 1.0)
        if mode == "mip":  # rgb = colour x opacity(max) = t(max)
            color.AddRGBPoint(0.0, 1.0, 1.0, 1.0)
            color.AddRGBPoint(65535.0, 1.0, 1.0, 1.0)
        else:  # emission t, opacity t: rgb contribution t x alpha
            color.AddRGBPoint(lo, 0.0, 0.0, 0.0)
            color.AddRGBPoint(hi, 1.0, 1.0, 1.0)
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(color)
        prop.SetScalarOpacity(opacity)
        prop.SetScalarOpacityUnitDistance(meta["opacity_unit_distance_um"])
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOff()

        mapper = vtk.vtkGPUVolumeRayCastMapper()
        mapper.SetInputData(image)
        if mode == "mip":
            mapper.SetBlendModeToMaximumIntensity()
        else:
            mapper.SetBlendModeToComposite()
        mapper.SetAutoAdjustSampleDistances(False)
        mapper.SetLockSampleDistanceToInputSpacing(False)
        mapper.SetSampleDistance(sample_distance_um)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetUseJittering(False)

        if self.volume is not None:
            self.renderer.RemoveVolume(self.volume)
        self.volume = vtk.vtkVolume()
        self.volume.SetMapper(mapper)
        self.volume.SetProperty(prop)
        self.renderer.AddVolume(self.volume)
        self.keep = (image, array, color, opacity, prop, mapper)
        self.diagonal = sum((n * s) ** 2 for n, s in zip(dims, spacing)) ** 0.5

    def render(self, pose):
        camera = self.renderer.GetActiveCamera()
        camera.ParallelProjectionOn()
        target = pose["target"]
        forward = pose["forward"]
        # Orthographic: the distance does not change the image; stand clear of the whole box.
        back = pose["distance"] + self.diagonal
        camera.SetFocalPoint(*target)
        camera.SetPosition(*[t - f * back for t, f in zip(target, forward)])
        camera.SetViewUp(*pose["up"])
        camera.SetParallelScale(0.5 * pose["ortho_height_um"])
        self.renderer.ResetCameraClippingRange()
        self.window.Render()
        pixels = self.vtk.vtkUnsignedCharArray()
        self.window.GetRGBACharPixelData(0, 0, self.width - 1, self.height - 1, 0, pixels)
        return self.ns.vtk_to_numpy(pixels).copy()


def time_vtk(renderer, meta):
    """One VTK timing run over the poses of `meta` (pose 0 warms up): wall and CPU ms per timed frame
    and the images of the reference poses."""
    vtk_ms = []
    vtk_cpu_ms = []
    vtk_images = {}
    wanted = {r["pose"] for r in meta["references"]}
    for i, pose in enumerate(meta["poses"]):
        c0 = time.process_time()  # the whole process: llvmpipe's threads included
        t0 = time.perf_counter()
        image = renderer.render(pose)
        ms = (time.perf_counter() - t0) * 1000.0
        cpu = (time.process_time() - c0) * 1000.0
        if i > 0:
            vtk_ms.append(ms)
            vtk_cpu_ms.append(cpu)
        if i in wanted:
            vtk_images[i] = image
    return vtk_ms, vtk_cpu_ms, vtk_images


def main():
    args = parse_args()
    try:
        import numpy as np
    except ImportError:
        print("vtk_compare: numpy not available: skipped")
        return SKIP
    if not os.path.exists(args.glew_shim):
        print("vtk_compare: GLEW shim missing: skipped")
        return SKIP
    # Before VTK loads GLEW: the shim's glewInit is found first in the global scope.
    ctypes.CDLL(os.path.abspath(args.glew_shim), mode=os.RTLD_GLOBAL | os.RTLD_NOW)
    try:
        import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (registers the GPU mapper)
        import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
        import vtkmodules.all as vtk
        from vtkmodules.util import numpy_support
    except ImportError as e:
        print(f"vtk_compare: VTK not available ({e}): skipped (Debian: apt-get install python3-vtk9)")
        return SKIP
    try:
        egl = EglSurfaceless()
    except (OSError, RuntimeError) as e:
        print(f"vtk_compare: no EGL surfaceless context ({e}): skipped")
        return SKIP
    vtk.vtkObject.GlobalWarningDisplayOff()

    renderer = VtkRenderer(vtk, numpy_support, args.size, args.size)
    rows = []
    gl_renderer = ""
    both = [float(d) for d in args.sample_distances.split(",") if d]
    fluocast_only = [float(d) for d in args.fluocast_only_distances.split(",") if d and float(d) not in both]
    for mode in [m for m in args.modes.split(",") if m]:
        first_dir = None  # the run that rendered this mode's references; later runs read them
        for distance in sorted(both + fluocast_only):
            run_dir = os.path.join(args.work_dir, f"{mode}_{distance:g}")
            cmd = [args.fluocast_tool, "--out-dir", run_dir, "--mode", mode, "--size", str(args.size),
                   "--frames", str(args.frames), "--references", str(args.references),
                   "--sample-distance", str(distance), "--reference-distance", str(args.reference_distance),
                   "--demo-dims", args.demo_dims]
            if first_dir is not None:
                cmd += ["--reference-from", first_dir]
            rounds = max(1, args.rounds)
            ours_rounds = []  # per round: (median wall ms, median CPU ms)
            vtk_rounds = []
            for r in range(rounds):
                subprocess.run(cmd, check=True)
                if first_dir is None:
                    first_dir = run_dir
                    cmd += ["--reference-from", first_dir]
                with open(os.path.join(run_dir, "fluocast.json")) as f:
                    meta = json.load(f)
                ours_rounds.append((meta["fluocast"]["frame_ms_median"], meta["fluocast"]["cpu_ms_median"]))
                if distance in both:
                    if r == 0:
                        dims = meta["volume"]["dims"]
                        voxels = np.fromfile(os.path.join(run_dir, meta["volume"]["file"]), dtype="<u2")
                        if voxels.size != dims[0] * dims[1] * dims[2]:
                            raise RuntimeError("volume file size does not match its dims")
                        renderer.set_volume(meta, voxels, mode, meta["sample_distance_um"])
                    vtk_ms, vtk_cpu_ms, vtk_images = time_vtk(renderer, meta)
                    vtk_rounds.append((float(np.median(vtk_ms)), float(np.median(vtk_cpu_ms))))
            gl_renderer = meta["renderer"]
            size = args.size
            ours_median = min(w for w, _ in ours_rounds)
            ours_cpu = min(c for _, c in ours_rounds)
            if distance not in both:
                scores = []
                for ref in meta["references"]:
                    reference = np.fromfile(os.path.join(run_dir, ref["reference"]), dtype=np.uint8)
                    ours = np.fromfile(os.path.join(run_dir, ref["fluocast"]), dtype=np.uint8)
                    scores.append(psnr_db(ours, reference))
                row = {"mode": mode, "sample_distance_voxels": distance, "frames": meta["fluocast"]["frames"],
                       "fluocast_ms_median": round(ours_median, 3), "fluocast_cpu_ms_median": round(ours_cpu, 3),
                       "fluocast_psnr_db": round(float(np.mean(scores)), 3), "fluocast_only": True,
                       "rounds_fluocast_ms": [[round(w, 3), round(c, 3)] for w, c in ours_rounds]}
                rows.append(row)
                print(f"{mode} step {distance:g}: fluocast {ours_median:.1f} ms ({ours_cpu:.1f} CPU) at "
                      f"{row['fluocast_psnr_db']:.2f} dB (fluocast only)")
                continue

            scores = []
            for k, ref in enumerate(meta["references"]):
                reference = np.fromfile(os.path.join(run_dir, ref["reference"]), dtype=np.uint8)
                ours = np.fromfile(os.path.join(run_dir, ref["fluocast"]), dtype=np.uint8)
                theirs = vtk_images[ref["pose"]]
                scores.append((psnr_db(ours, reference), psnr_db(theirs, reference)))
                for name, img in (("reference", reference), ("fluocast", ours), ("vtk", theirs)):
                    write_png(os.path.join(run_dir, f"{name}_{k}.png"), img, size, size)
                np.asarray(theirs, dtype=np.uint8).tofile(os.path.join(run_dir, f"vtk_{k}.rgba"))

            vtk_median = min(w for w, _ in vtk_rounds)
            vtk_cpu = min(c for _, c in vtk_rounds)
            row = {
                "mode": mode,
                "sample_distance_voxels": distance,
                "fluocast_only": False,
                "frames": len(vtk_ms),
                "fluocast_ms_median": round(ours_median, 3),
                "vtk_ms_median": round(vtk_median, 3),
                "speedup": round(vtk_median / ours_median, 3) if ours_median > 0 else None,
                "fluocast_cpu_ms_median": round(ours_cpu, 3),
                "vtk_cpu_ms_median": round(vtk_cpu, 3),
                "cpu_speedup": round(vtk_cpu / ours_cpu, 3) if ours_cpu > 0 else None,
                "fluocast_psnr_db": round(float(np.mean([s[0] for s in scores])), 3),
                "vtk_psnr_db": round(float(np.mean([s[1] for s in scores])), 3),
                "per_pose_psnr_db": [{"pose": r["pose"], "fluocast": round(s[0], 3), "vtk": round(s[1], 3)}
                                     for r, s in zip(meta["references"], scores)],
                "rounds_fluocast_ms": [[round(w, 3), round(c, 3)] for w, c in ours_rounds],
                "rounds_vtk_ms": [[round(w, 3), round(c, 3)] for w, c in vtk_rounds],
            }
            rows.append(row)
            print(f"{mode} step {distance:g}: fluocast {ours_median:.1f} ms ({ours_cpu:.1f} CPU) at "
                  f"{row['fluocast_psnr_db']:.2f} dB, VTK {vtk_median:.1f} ms ({vtk_cpu:.1f} CPU) at "
                  f"{row['vtk_psnr_db']:.2f} dB, speed-up {row['speedup']} (CPU {row['cpu_speedup']})")

    # Equal or lower error: for each VTK row, the fastest fluocast row of the same mode at least as
    # accurate (by CPU time, the figure least disturbed by other load on a shared machine).
    matched = []
    for theirs in [r for r in rows if not r["fluocast_only"]]:
        candidates = [r for r in rows if r["mode"] == theirs["mode"] and r["fluocast_psnr_db"] >= theirs["vtk_psnr_db"]]
        if not candidates:
            matched.append({"mode": theirs["mode"], "vtk_sample_distance_voxels": theirs["sample_distance_voxels"],
                            "vtk_psnr_db": theirs["vtk_psnr_db"], "fluocast": None})
            continue
        ours = min(candidates, key=lambda r: r["fluocast_cpu_ms_median"])
        matched.append({
            "mode": theirs["mode"],
            "vtk_sample_distance_voxels": theirs["sample_distance_voxels"],
            "vtk_psnr_db": theirs["vtk_psnr_db"],
            "vtk_cpu_ms_median": theirs["vtk_cpu_ms_median"],
            "vtk_ms_median": theirs["vtk_ms_median"],
            "fluocast_sample_distance_voxels": ours["sample_distance_voxels"],
            "fluocast_psnr_db": ours["fluocast_psnr_db"],
            "fluocast_cpu_ms_median": ours["fluocast_cpu_ms_median"],
            "fluocast_ms_median": ours["fluocast_ms_median"],
            "cpu_speedup": round(theirs["vtk_cpu_ms_median"] / ours["fluocast_cpu_ms_median"], 3),
            "speedup": round(theirs["vtk_ms_median"] / ours["fluocast_ms_median"], 3),
        })
        m = matched[-1]
        print(f"{m['mode']} equal or lower error: VTK step {m['vtk_sample_distance_voxels']:g} ({m['vtk_psnr_db']:.2f} dB, "
              f"{m['vtk_cpu_ms_median']:.1f} CPU ms) vs fluocast step {m['fluocast_sample_distance_voxels']:g} "
              f"({m['fluocast_psnr_db']:.2f} dB, {m['fluocast_cpu_ms_median']:.1f} CPU ms): {m['cpu_speedup']}x "
              f"(wall {m['speedup']}x)")

    result = {
        "gpu": {"renderer": gl_renderer},
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "dataset": {"demo_dims": args.demo_dims, "channel": 0},
        "size": args.size,
        "timing": "median wall ms per frame (render + RGBA8 readback) and median process CPU ms per frame "
                  "(llvmpipe threads included), orthographic camera orbiting 2 deg/frame; with rounds > 1 the "
                  "least of the per-round medians (rounds_*: each round's wall and CPU medians)",
        "frames": args.frames,
        "rounds": max(1, args.rounds),
        "error": f"PSNR (RGB, 8-bit) against the CPU twin at {args.reference_distance:g} voxel steps",
        "results": rows,
        "equal_or_lower_error": matched,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    del egl
    broken = [f"{r['mode']} step {r['sample_distance_voxels']:g}: {who} {r[who + '_psnr_db']:.1f} dB"
              for r in rows for who in ("fluocast", "vtk") if who + "_psnr_db" in r and r[who + "_psnr_db"] < SANE_PSNR_DB]
    if broken:
        print("vtk_compare: images far from the reference (not a rendering of the scene): " + "; ".join(broken))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
