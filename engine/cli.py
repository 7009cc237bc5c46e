"""The ``illum`` command.

    illum render [SCENE] [-o OUT] [--mode M] [--samples N] [--frame F] [--json R] [--denoise]
    illum gamut IMAGE [-o OUT.png]
    illum sheet SCENE / illum compare SCENE   (where built)
    illum raytree SCENE --pixel X,Y [--json [OUT]]   (one pixel's WHITTED ray tree)
    illum figures [--out docs/figures] [--quick] [--only NAME,...]   (the chapter's figures)
    illum modes

SCENE is ``demo`` (the embedded scene, the default), a ``.blend`` file, or a
``scenes/*.py`` builder; the last two need Blender's ``bpy`` module (installed
with ``pip install -e .[blender]``) and go through the add-on's exporter.
Ctrl-C stops the render cleanly and still writes the partial image.
``--denoise`` denoises with Intel OIDN (``pip install pyoidn``), guided by
the Denoising Albedo / Normal passes PATH then writes; the raw image is kept
beside it (OUT_noisy.EXT, and the "Noisy Image" pass in an EXR), as Cycles
keeps its Noisy Image.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time


def _load_scene(spec, frame, width=None, height=None, percent=None):
    """(engine.Scene, illum settings dict from the file or {})."""
    if spec in (None, "demo"):
        from .demo import demo_scene
        if width or height or percent:          # the demo is 320 x 240: one side keeps the aspect
            w, h = width or round((height or 240) * 4 / 3), height or round((width or 320) * 3 / 4)
            f = (percent or 100) / 100.0
            return demo_scene(max(1, round(w * f)), max(1, round(h * f))), {}
        return demo_scene(), {}
    if not os.path.exists(spec):
        raise ValueError(f"scene {spec!r}: no such file (give 'demo', a .blend or a scenes/*.py builder)")
    if os.path.isdir(spec):
        raise ValueError(f"scene {spec!r}: is a directory, not a .blend file or a .py builder")
    ext = os.path.splitext(spec)[1].lower()
    if ext not in (".blend", ".py"):
        raise ValueError(f"scene {spec!r}: expected 'demo', a .blend file or a .py scene builder")
    try:
        import importlib
        loader = importlib.import_module("addon.loader")   # the add-on side knows Blender; engine does not
    except ImportError as exc:
        raise ValueError(f"scene {spec!r}: reading {ext} files needs Blender's bpy module "
                         f"(pip install -e '.[blender]'): {exc}") from None
    try:
        return loader.load_scene(spec, frame=frame, width=width, height=height, percent=percent)
    except ValueError:
        raise
    except SyntaxError as exc:          # a builder that does not parse
        raise ValueError(f"scene {spec!r}: SyntaxError: {exc.msg} (line {exc.lineno})") from exc
    except RuntimeError as exc:         # Blender refusing the file (truncated, not a .blend)
        msg = str(exc).strip().replace("Error: ", "").splitlines()[0] if str(exc).strip() else "cannot be read"
        raise ValueError(f"scene {spec!r}: Blender cannot open it: {msg}") from exc
    except Exception as exc:            # noqa: BLE001  (a builder raising)
        raise ValueError(f"scene {spec!r}: the builder failed: {type(exc).__name__}: {exc}") from exc


def _progress_bar(enabled):
    """A tqdm bar fed by ProgressEvents; returns (callback, close)."""
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm
    bar = tqdm(total=1000, unit="‰", bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}",
               file=sys.stderr, dynamic_ncols=True)
    state = {"n": 0, "phase": None}

    def cb(ev):
        if ev.phase != state["phase"]:
            state["phase"] = ev.phase
            bar.set_description(ev.phase)
        n = int(ev.fraction * 1000)
        if n > state["n"]:
            bar.update(n - state["n"])
            state["n"] = n
        if ev.message:
            bar.set_postfix_str(ev.message, refresh=False)
    return cb, bar.close


def _check_outputs(args, path):
    """Every file the render will write, checked before the scene loads (issue 23: a bad
    path used to fail after the whole render, and the image was lost)."""
    from .imageio import IMAGE_EXTENSIONS, check_output
    check_output(path, "output", IMAGE_EXTENSIONS)
    if args.denoise:
        root, ext = os.path.splitext(path)
        check_output(f"{root}_noisy{ext}", "output (the raw image beside the denoised one)")
    if args.json:
        check_output(args.json, "--json")


def _write_or_keep(write, path, what):
    """``write(path)``; if that still fails at the end (the disk filled, the directory
    went away), the finished render goes to a file in the temporary directory and the
    error says where — it is never thrown away."""
    try:
        write(path)
        return path
    except OSError as exc:
        import tempfile
        root, ext = os.path.splitext(os.path.basename(path))
        fd, keep = tempfile.mkstemp(prefix=f"illum-{root}-", suffix=ext)
        os.close(fd)
        write(keep)
        raise ValueError(f"{what} {path}: could not be written ({exc.strerror or exc}); "
                         f"the render was kept in {keep}") from None


def _settings_from(args, file_settings):
    """RenderSettings from the file's settings overridden by the command line."""
    from .render import RenderSettings
    fields = dict(file_settings)
    for name in ("mode", "samples", "max_depth", "seed", "time_limit", "noise_threshold",
                 "adaptive_min_samples", "filter", "threads", "shading", "model"):
        v = getattr(args, name, None)
        if v is not None:
            fields[name] = v
    if args.shadows:
        fields["shadows"] = True
    # The file's settings carry every mode's options: keep those the mode rendered reads
    # (an option given here with --option is kept whatever the mode, and checked).
    from .modespec import SPECS
    mode = str(fields.get("mode", "AUTO")).upper()
    if mode in SPECS and fields.get("options"):
        reads = {o.key for o in SPECS[mode].options}
        fields["options"] = {k: v for k, v in fields["options"].items() if k in reads}
    if args.option:
        opts = dict(fields.get("options") or {})
        for item in args.option:
            if "=" not in item:
                raise ValueError(f"--option {item!r}: expected KEY=VALUE")
            k, v = item.split("=", 1)
            try:
                opts[k.strip()] = json.loads(v)
            except json.JSONDecodeError:
                opts[k.strip()] = v
        fields["options"] = opts
    if args.denoise:
        from .denoise import _oidn
        _oidn()                 # fail before rendering, with the install command
        fields["options"] = dict(fields.get("options") or {}, denoising_passes=True)
    return RenderSettings(**{k: v for k, v in fields.items() if k in RenderSettings.__dataclass_fields__})


def cmd_render(args):
    from . import render as render_fn
    from .imageio import write_image, write_text
    from .render import RenderSettings
    if args.cluster or args.frames or args.resume or args.tiles:
        return cmd_render_cluster(args)
    t0 = time.perf_counter()
    out_path = args.output
    if out_path:
        _check_outputs(args, out_path)
    scene, file_settings = _load_scene(args.scene, args.frame, args.width, args.height, args.percent)
    t_load = time.perf_counter() - t0
    settings = _settings_from(args, file_settings)
    path = out_path or f"{scene.name}.png"
    if not out_path:
        _check_outputs(args, path)
    settings.validate()                  # bad settings refused before the progress bar starts
    cancelled = {"flag": False, "signal": None}

    def on_signal(signum, frame):
        # SIGINT (Ctrl-C) and SIGTERM (what a farm manager sends): stop, write the partial image
        if cancelled["flag"]:
            raise KeyboardInterrupt
        cancelled["flag"], cancelled["signal"] = True, signum
        name = "interrupted" if signum == signal.SIGINT else "terminated"
        print(f"\n{name}: finishing the current chunk and writing the partial image "
              "(Ctrl-C again to abort)", file=sys.stderr)
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    cb, close = _progress_bar(not args.quiet)
    try:
        out = render_fn(scene, settings, progress=cb, cancel=lambda: cancelled["flag"])
    finally:
        close()
        for s, h in old.items():
            signal.signal(s, h)
    out.stats["timings"]["load"] = t_load
    noisy_path = None
    if args.denoise:
        from .denoise import denoise_output
        denoise_output(out)
        root, ext = os.path.splitext(path)
        noisy_path = _write_or_keep(lambda p: write_image(p, out.passes["Noisy Image"]),
                                    f"{root}_noisy{ext}", "output")
        out.stats["denoise"]["noisy_output"] = noisy_path
    path = _write_or_keep(lambda p: write_image(p, out.image, out.passes), path, "output")
    s = out.stats
    print(f"{path}: {scene.camera.width}x{scene.camera.height}, mode {s['mode']}, "
          f"{s['samples']} spp, {s['timings']['total']:.2f} s render "
          f"({s['rays_per_second'] / 1e6:.2f} Mrays/s)"
          + (" [cancelled: partial image]" if out.cancelled else ""), file=sys.stderr)
    if noisy_path:
        d = s["denoise"]
        print(f"denoised with {d['denoiser']} (guides: {', '.join(d['guides']) or 'none'}) in "
              f"{d['time']:.2f} s; raw image: {noisy_path}", file=sys.stderr)
    for w in s.get("warnings", []):
        print(f"warning: {w}", file=sys.stderr)
    if s.get("left_out"):
        print("left out: " + "; ".join(s["left_out"]), file=sys.stderr)
    if args.json:
        report = {"scene": scene.name, "output": path, "noisy_output": noisy_path, "cancelled": out.cancelled,
                  "settings": {k: getattr(settings, k) for k in RenderSettings.__dataclass_fields__},
                  "stats": s, "log": out.log}
        _write_or_keep(lambda p: write_text(p, json.dumps(report, indent=2, default=_json_default)),
                       args.json, "--json")
    if out.cancelled:
        return 128 + int(cancelled["signal"] or signal.SIGINT)     # 130 Ctrl-C, 143 SIGTERM
    return 0


def _on_signals(flag):
    """Install SIGINT / SIGTERM handlers that set flag["flag"] (a second one aborts);
    returns the previous handlers."""
    def on_signal(signum, frame):
        if flag["flag"]:
            raise KeyboardInterrupt
        flag["flag"], flag["signal"] = True, signum
        print(f"\n{'interrupted' if signum == signal.SIGINT else 'terminated'}: stopping; every finished "
              f"frame is written (Ctrl-C again to abort)", file=sys.stderr)
    return {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}


def cmd_render_cluster(args):
    """``illum render SCENE --cluster ADDR [--frames A-B [--step N] [--resume] | --tiles N]``:
    frames as Dask tasks, or a still split into tiles (engine/cluster.py)."""
    from . import cluster
    from .imageio import IMAGE_EXTENSIONS, check_output, write_image, write_text
    from .render import ProgressEvent, RenderSettings
    if not args.cluster:
        raise ValueError("--frames / --tiles / --resume need --cluster (local:N for N worker processes "
                         "on this machine, or tcp://HOST:8786)")
    if args.denoise:
        raise ValueError("--denoise with --cluster: not supported (denoise the frames afterwards)")
    if args.frames and args.frame is not None:
        raise ValueError("--frame and --frames: give one")
    if args.frames and args.tiles:
        raise ValueError("--tiles splits a still; with --frames every frame is one task")
    if args.resume and not args.frames:
        raise ValueError("--resume skips frames already written: it needs --frames")
    frames = cluster.parse_frames(args.frames, args.step or 1) if args.frames else None
    if args.step and not frames:
        raise ValueError("--step needs --frames")
    out = args.output or (f"{os.path.splitext(os.path.basename(args.scene))[0]}_####.png" if frames
                          else f"{os.path.splitext(os.path.basename(args.scene))[0]}.png")
    for p in ([cluster.frame_path(out, frames[0])] if frames else [out]):
        check_output(p, "output", IMAGE_EXTENSIONS)
    if args.json:
        check_output(args.json, "--json")
    first = frames[0] if frames else args.frame
    t0 = time.perf_counter()
    scene, file_settings = _load_scene(args.scene, first, args.width, args.height, args.percent)
    t_load = time.perf_counter() - t0
    settings = _settings_from(args, file_settings)
    settings.validate()
    client, close = cluster.connect(args.cluster)
    flag = {"flag": False, "signal": None}
    cb, close_bar = _progress_bar(not args.quiet)
    old = _on_signals(flag)
    try:
        n_workers = len(client.scheduler_info()["workers"])
        if args.cluster.startswith("local:") and not settings.threads:
            settings.threads = max(1, (os.cpu_count() or 1) // max(1, n_workers))
        progress = None if cb is None else (
            lambda done, total, msg: cb(ProgressEvent(done / max(total, 1), "frames" if frames else "tiles", msg)))
        if frames:
            spec = args.scene
            job = {"scene": os.path.abspath(spec) if os.path.exists(spec) else spec,
                   "width": args.width, "height": args.height, "percent": args.percent}
            if os.path.isfile(spec):
                job.update(size=os.path.getsize(spec), mtime=os.path.getmtime(spec))

            def load(f):
                if f == first:
                    return scene
                return _load_scene(spec, f, args.width, args.height, args.percent)[0]
            report = cluster.render_frames(client, frames, load, settings, out, job=job, resume=args.resume,
                                           progress=progress, cancel=lambda: flag["flag"])
            report["export_seconds"] += t_load
            print(f"{len(report['written'])} frames written, {len(report['skipped'])} already there "
                  f"(--resume), of {len(frames)}; {report['seconds']:.2f} s on {n_workers} workers"
                  + (" [cancelled]" if report["cancelled"] else ""), file=sys.stderr)
            result = {"scene": args.scene, "output": out, "cancelled": report["cancelled"],
                      "settings": {k: getattr(settings, k) for k in RenderSettings.__dataclass_fields__},
                      "cluster": report}
            cancelled = report["cancelled"]
        else:
            r = cluster.render_tiles(client, scene, settings, tiles=args.tiles, progress=progress,
                                     cancel=lambda: flag["flag"])
            cancelled = r.cancelled
            if not cancelled:
                _write_or_keep(lambda p: write_image(p, r.image, r.passes), out, "output")
            s = r.stats
            print(f"{out}: {scene.camera.width}x{scene.camera.height}, mode {s['mode']}, {s.get('samples')} spp, "
                  f"{s['cluster']['tiles']} tiles on {n_workers} workers, {s['timings']['total']:.2f} s"
                  + (" [cancelled: nothing written]" if cancelled else ""), file=sys.stderr)
            result = {"scene": args.scene, "output": out, "cancelled": cancelled,
                      "settings": {k: getattr(settings, k) for k in RenderSettings.__dataclass_fields__},
                      "stats": s, "log": r.log}
    finally:
        close_bar()
        for sig, h in old.items():
            signal.signal(sig, h)
        close()
    if args.json:
        _write_or_keep(lambda p: write_text(p, json.dumps(result, indent=2, default=_json_default)),
                       args.json, "--json")
    if cancelled:
        return 128 + int(flag["signal"] or signal.SIGINT)
    return 0


def _json_default(o):
    import numpy as np
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def cmd_modes(args):
    from .modespec import SPECS, describe
    from .render import MODES, available_modes
    built = available_modes()
    for m in MODES:
        if getattr(args, "options", False):
            print(("\n" if m != MODES[0] else "") + "\n".join(describe(m))
                  + ("" if m in built else "\n  (not built yet)"))
        else:
            print(f"{m:12s} {'built' if m in built else 'not built yet'}  {SPECS[m].doc}")
    return 0


# Subcommands implemented by their own modules, each with main(argv) -> int.
_MODULE_COMMANDS = {"gamut": ("engine.gamut", "CIE 1931 chromaticity plot of an image"),
                    "sheet": ("engine.sheet", "comparison sheet: shading x reflection model"),
                    "compare": ("reference.compare", "error against run time versus Cycles"),
                    "raytree": ("engine.inspect_raytree", "the ray tree of one pixel (WHITTED), node by node"),
                    "figures": ("engine.figures.cli", "the illumination chapter's figures, with their numbers")}


def _module_command(name):
    import importlib
    try:
        return importlib.import_module(_MODULE_COMMANDS[name][0])
    except ModuleNotFoundError as exc:
        if exc.name == _MODULE_COMMANDS[name][0]:
            return None
        raise


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v}: expected a positive integer")
    return v


def build_parser():
    from .render import MODES
    p = argparse.ArgumentParser(prog="illum", description="classic illumination algorithms, measured against Cycles")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene to EXR (linear) or PNG (sRGB)")
    r.add_argument("scene", nargs="?", default="demo", help="'demo' (default), a .blend, or a scenes/*.py builder")
    r.add_argument("-o", "--output", help="output .png or .exr (default: SCENE_NAME.png)")
    r.add_argument("--mode", type=str.upper, choices=MODES)
    r.add_argument("--samples", type=_positive_int)
    r.add_argument("--max-depth", dest="max_depth", type=int)
    r.add_argument("--seed", type=int)
    r.add_argument("--time-limit", dest="time_limit", type=float)
    r.add_argument("--noise-threshold", dest="noise_threshold", type=float,
                   help="adaptive sampling: a pixel stops when its error estimate falls below this "
                        "(PATH; other modes stop the whole image)")
    r.add_argument("--adaptive-min-samples", dest="adaptive_min_samples", type=int,
                   help="samples before adaptive sampling may stop a pixel (0 = automatic)")
    r.add_argument("--filter", type=str.upper)
    r.add_argument("--shading", type=str.upper)
    r.add_argument("--model", type=str.upper)
    r.add_argument("--shadows", action="store_true", help="shadow rays in LOCAL")
    r.add_argument("--threads", type=int)
    r.add_argument("-f", "--frame", type=int)
    r.add_argument("--width", type=_positive_int)
    r.add_argument("--height", type=_positive_int)
    r.add_argument("--percent", type=_positive_int, help="resolution percentage")
    r.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a mode option (settings.options), e.g. --option fresnel=true --option sampler=sobol; "
                        "values are parsed as JSON where possible, else kept as text")
    r.add_argument("--denoise", action="store_true",
                   help="denoise with Intel OIDN (needs pyoidn: pip install pyoidn), guided by the "
                        "Denoising Albedo / Normal passes; the raw image is written as OUT_noisy.EXT")
    r.add_argument("--json", help="write stats (timings, rays, rays/s, convergence log) to this file")
    c = r.add_argument_group("cluster (Dask distributed: pip install 'illum[cluster]')")
    c.add_argument("--cluster", metavar="ADDR",
                   help="render on Dask workers: local:N (N worker processes here) or tcp://HOST:8786")
    c.add_argument("--frames", metavar="A-B", help="render frames A..B (each frame one task); -o names "
                   "them, its '#'s the zero-padded frame number (out_####.exr)")
    c.add_argument("--step", type=_positive_int, help="every N-th frame of --frames")
    c.add_argument("--resume", action="store_true",
                   help="skip frames already written with the same settings (their .illum.json sidecar)")
    c.add_argument("--tiles", type=_positive_int,
                   help="a still: split into about N tiles (default 2 per worker), merged bit for bit")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    mp = sub.add_parser("modes", help="list the modes and whether each is built")
    mp.add_argument("--options", action="store_true",
                    help="every mode's passes and options (--option KEY=VALUE) with defaults and limits")
    for name, (_, help_text) in _MODULE_COMMANDS.items():
        if _module_command(name) is not None:
            g = sub.add_parser(name, help=help_text, add_help=False)
            g.add_argument("rest", nargs=argparse.REMAINDER)
    return p


def main(argv=None):
    """Every failure ends in one ``illum: error:`` line (rc 2 for bad input, 1 for anything
    else); ``--debug`` (anywhere on the line) adds the traceback."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    from .denoise import DenoiseUnavailable
    try:
        if argv[:1] and argv[0] in _MODULE_COMMANDS:
            mod = _module_command(argv[0])
            if mod is not None:
                return int(mod.main(argv[1:]) or 0)
        args = build_parser().parse_args(argv)
        if args.command == "render":
            return cmd_render(args)
        if args.command == "modes":
            return cmd_modes(args)
    except (ValueError, DenoiseUnavailable) as exc:
        _report(exc, debug, f"illum: error: {exc}")
        return 2
    except Exception as exc:        # noqa: BLE001  (never a bare traceback)
        _report(exc, debug, f"illum: error: {type(exc).__name__}: {exc}")
        return 1
    return 1


def _report(exc, debug, line):
    if debug:
        import traceback
        traceback.print_exception(exc)
    print(line + ("" if debug else "  (--debug shows the traceback)"
                  if not isinstance(exc, ValueError) or exc.__cause__ is not None else ""),
          file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
