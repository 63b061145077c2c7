#!/usr/bin/env python3
"""Plot the contact force network of direct_shear runs in a vertical slice (cf. Figs. 4.9-4.10).

    python3 scripts/plot_force_network.py RUN_FOLDER [RUN_FOLDER ...] --at 0,6 --out PLOT.png \
        [--labels a,b] [--slice 4] [--all]

One row per run folder, one column per shear displacement of --at (mm; the nearest frame of
contacts.pvd is used, found from the times in shear.csv). Each contact whose two ends lie
within +-SLICE/2 mm of the shear plane y = 0 is drawn as a line between the centres in the
x-z plane, its width proportional to the normal force; as in the dissertation only forces
above the mean normal force of the frame are drawn unless --all is given. Needs python3 with
VTK (Debian: python3-vtk9, installed with libvtk9-dev) and matplotlib.
"""

import bisect
import csv
import os
import re
import sys

import plot_common


class RunError(Exception):
    """A one-line problem with a run folder."""


def shear_times(folder):
    """(displacement_mm, time_s) pairs from FOLDER/shear.csv."""
    path = os.path.join(folder, "shear.csv")
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except OSError as err:
        raise RunError(f"{path}: cannot open: {err.strerror}") from None
    if len(rows) < 2 or "time_s" not in rows[0] or "shear_displacement_mm" not in rows[0]:
        raise RunError(f"{path}: needs a header with time_s and shear_displacement_mm and data rows")
    it, idisp = rows[0].index("time_s"), rows[0].index("shear_displacement_mm")
    return [(float(r[idisp]), float(r[it])) for r in rows[1:] if r]


def frames(folder):
    """[(time, file)] of FOLDER/contacts.pvd."""
    path = os.path.join(folder, "contacts.pvd")
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as err:
        raise RunError(f"{path}: cannot open: {err.strerror}") from None
    out = [(float(t), os.path.join(folder, f))
           for t, f in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', text)]
    if not out:
        raise RunError(f"{path}: no data sets")
    return out


def frame_at(table, series, displacement_mm):
    """The contacts file of `series` (frames()) nearest to a shear displacement of `table`
    (shear_times()), and that frame's displacement."""
    disp = [d for d, _ in table]
    k = min(max(bisect.bisect_left(disp, displacement_mm), 0), len(disp) - 1)
    t_want = table[k][1]
    t, path = min(series, key=lambda item: abs(item[0] - t_want))
    # The frame's own displacement, from the nearest record in time.
    _, d_frame = min(((abs(tt - t), d) for d, tt in table))
    return path, d_frame


def read_network(path, half_slice, above_mean):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    if not os.path.exists(path):
        raise RunError(f"{path}: no such file")
    # A distributed run's frame is a .pvtp summary of one piece per process.
    reader = vtk.vtkXMLPPolyDataReader() if path.endswith(".pvtp") else vtk.vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    data = reader.GetOutput()
    if data.GetNumberOfCells() == 0:
        raise RunError(f"{path}: no contacts")
    points = vtk_to_numpy(data.GetPoints().GetData())
    lines = vtk_to_numpy(data.GetLines().GetData()).reshape(-1, 3)[:, 1:]
    force = vtk_to_numpy(data.GetCellData().GetArray("normal_force_magnitude"))
    a, b = points[lines[:, 0]], points[lines[:, 1]]
    keep = (abs(a[:, 1]) < half_slice) & (abs(b[:, 1]) < half_slice)
    if above_mean:
        keep &= force > force.mean()
    return a[keep], b[keep], force[keep], force.mean()


def main(argv=None):
    parser = plot_common.parser(__doc__, "folder", "direct_shear output folder(s)",
                                "comma-separated row titles, one per folder")
    parser.add_argument("--at", default="0,6", help="shear displacements in mm (default 0,6)")
    parser.add_argument("--slice", type=float, default=4.0, help="slice thickness in mm (default 4)")
    parser.add_argument("--all", action="store_true", help="draw every contact, not only above the mean")
    args = parser.parse_args(argv)
    labels = plot_common.labels(parser, args.labels, args.folder, "folder(s)")
    try:
        at = [float(v) for v in args.at.split(",")]
    except ValueError:
        parser.error(f"--at expects comma-separated numbers in mm, got '{args.at}'")
    if not args.slice > 0:
        parser.error(f"--slice must be > 0 mm, got {args.slice}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection
        import vtk  # noqa: F401
    except ImportError as err:
        print(f"plot_force_network.py: {err} (Debian: python3-matplotlib, python3-vtk9)", file=sys.stderr)
        return 1
    fig, axes = plt.subplots(len(args.folder), len(at), figsize=(5.5 * len(at), 3.4 * len(args.folder)),
                             squeeze=False)
    try:
        for row, (folder, label) in enumerate(zip(args.folder, labels)):
            table, series = shear_times(folder), frames(folder)
            for col, d in enumerate(at):
                path, d_frame = frame_at(table, series, d)
                a, b, f, mean = read_network(path, 0.5e-3 * args.slice, not args.all)
                ax = axes[row][col]
                segments = [[(p[0] * 1e3, p[2] * 1e3), (q[0] * 1e3, q[2] * 1e3)] for p, q in zip(a, b)]
                width = 2.5 * f / f.max() if len(f) else []
                ax.add_collection(LineCollection(segments, linewidths=width, colors="k"))
                ax.autoscale()
                ax.set_aspect("equal")
                ax.set_title(f"{label}, {d_frame:.1f} mm: {len(f)} contacts"
                             f"{'' if args.all else f' above the mean {mean:.3g} N'}", fontsize="small")
                ax.set_xlabel("x (mm)")
                ax.set_ylabel("z (mm)")
    except RunError as err:
        print(f"plot_force_network.py: {err}", file=sys.stderr)
        return 1
    fig.tight_layout()
    return plot_common.save(fig, args.out, "plot_force_network.py", dpi=130)


if __name__ == "__main__":
    sys.exit(main())
