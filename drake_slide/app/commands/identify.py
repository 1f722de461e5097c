"""``drake-slide identify``: fit the spring fingers to a fingertip trajectory (Sec. 5.7.2).

    drake-slide identify FILE [--json] [--out DIR]         # identify, Table 5.1-style report
    drake-slide identify --make-synthetic FILE [--seed N]  # write a synthetic experiment

FILE is the CSV format of ``planning.spring.identify`` (columns t, hand_x, hand_y, finger1_x,
finger1_y, finger2_x, finger2_y; seconds and metres, fingertips in the object frame).
The synthetic experiment is the thesis' set-up: the hand moves 0.15 m in -y over 10 s,
5000 samples, Table 5.1's optimal column as the truth, 0.5 mm fingertip and 0.2 mm hand
noise. When the file records its truth (synthetic files do) the report compares with it.
Outputs (default ``out/identify``): ``summary.json`` and ``identification.png``
(Fig. 5.9-like), written atomically.
"""

import json
import sys
from pathlib import Path


def add_arguments(parser) -> None:
    parser.add_argument("file", nargs="?", metavar="FILE",
                        help="fingertip trajectory CSV to identify from")
    parser.add_argument("--make-synthetic", metavar="FILE",
                        help="write a synthetic Sec. 5.7.2 experiment to FILE and exit")
    parser.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    parser.add_argument("--samples", type=int, default=5000,
                        help="samples of the synthetic experiment (default 5000)")
    parser.add_argument("--noise-mm", type=float, default=0.5,
                        help="fingertip noise sigma of the synthetic experiment [mm] "
                             "(default 0.5; the hand's is 0.4 of it)")
    parser.add_argument("--method", choices=("least-squares", "snopt"), default="least-squares",
                        help="least-squares: scipy.optimize.least_squares, soft_l1 loss "
                             "(default); snopt: one MathematicalProgram solved by SNOPT")
    parser.add_argument("--stride", type=int, default=10,
                        help="simulate every STRIDE-th sample (default 10)")
    parser.add_argument("--out", default="out/identify", metavar="DIR",
                        help="output folder (default: out/identify)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figure")


def run(args) -> int:
    from drake_slide.atomic import atomic_path
    from planning.spring import identify

    if args.make_synthetic:
        if args.file:
            raise ValueError("give either FILE (identify) or --make-synthetic FILE, not both")
        noise = 1e-3 * float(args.noise_mm)
        trajectory = identify.make_synthetic_trajectory(
            seed=args.seed, samples=args.samples, fingertip_noise=noise,
            hand_noise=0.4 * noise)
        path = identify.write_trajectory_csv(args.make_synthetic, trajectory)
        if args.json:
            print(json.dumps({"written": str(path), "samples": trajectory.samples,
                              "seed": args.seed}))
        else:
            print(f"wrote {path} ({trajectory.samples} samples, seed {args.seed})")
        return 0
    if not args.file:
        raise ValueError("FILE is required (or use --make-synthetic FILE)")
    trajectory = identify.read_trajectory_csv(args.file)
    result = identify.identify_spring_parameters(trajectory, method=args.method,
                                                 stride=args.stride)
    truth = identify.truth_from_metadata(trajectory.metadata)
    summary = result.summary(truth)
    summary["file"] = str(args.file)
    out = Path(args.out)
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    if not args.no_figures:
        from drake_slide.app.figures.spring import identification_figure, save_figure

        save_figure(identification_figure(trajectory, result), out / "identification.png")
    if args.json:
        print(json.dumps(summary, indent=2, default=float))
    else:
        print(f"identification from {args.file}: {result.samples} samples, "
              f"{result.solve_time:.1f} s ({result.solver}, {result.solver_status})")
        print(result.table(truth))
        print(f"mean absolute fingertip error {1e3 * result.mean_abs_error:.3f} mm "
              f"(residual sigma {1e3 * result.residual_sigma:.3f} mm)")
        print(f"wrote {out}/", file=sys.stderr)
    return 0 if result.success else 1
