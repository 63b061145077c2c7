#!/usr/bin/env python3
"""Renders one frame of a direct_shear run (the VTK files that ParaView opens through
scene.pvd) to a PNG: the particles as translucent spheres, the contact force network as
tubes whose radius and colour follow the normal force (contacts above the mean force), the
plates and the cap as surfaces, the rings as faint surfaces, seen from the side.

    render_frame.py RUN_FOLDER --out image.png [--peak | --time T] [--size 1200,900]

--peak (default) takes the frame nearest the time of the largest shear stress in
RUN_FOLDER/shear.csv; --time T the frame nearest T seconds. Needs VTK's Python module
(Debian: python3-vtk9) and a display; without one, run it under xvfb-run -a (Debian: xvfb).
Exit status 2 on bad input (a missing folder, file or frame), naming it.
"""
import argparse
import csv
import math
import os
import sys
import xml.etree.ElementTree as ET

PROG = "render_frame.py"


def fail(msg):
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    sys.exit(2)


def frames(folder):
    """{time: {part name: file}} from scene.pvd; the part name is the file name's stem
    without its frame number (particles, contacts, wall_bottom_plate, ...). A distributed
    run lists its summaries (.pvtu, .pvtp), which name the ranks' pieces."""
    pvd = os.path.join(folder, "scene.pvd")
    if not os.path.isfile(pvd):
        fail(f"{pvd}: no such file (a direct_shear output folder holds scene.pvd)")
    try:
        root = ET.parse(pvd).getroot()
    except ET.ParseError as e:
        fail(f"{pvd}: not a readable .pvd collection ({e})")
    out = {}
    for d in root.iter("DataSet"):
        f = d.get("file", "")
        stem = os.path.basename(f).rsplit(".", 1)[0]
        name = stem.rsplit("_", 1)[0] if "_" in stem else stem
        out.setdefault(float(d.get("timestep", "0")), {})[name] = os.path.join(folder, f)
    if not out:
        fail(f"{pvd}: lists no frames")
    return out


def peak_time(folder):
    path = os.path.join(folder, "shear.csv")
    if not os.path.isfile(path):
        fail(f"{path}: no such file (--peak needs the run's shear record; or give --time)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    rows = [r for r in rows if r.get("shear_stress_kPa") not in (None, "")]
    if not rows:
        fail(f"{path}: no rows with shear_stress_kPa")
    best = max(rows, key=lambda r: float(r["shear_stress_kPa"]))
    return float(best["time_s"]), float(best["shear_displacement_mm"]), float(best["shear_stress_kPa"])


def main():
    p = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder")
    p.add_argument("--out", required=True)
    p.add_argument("--time", type=float)
    p.add_argument("--peak", action="store_true")
    p.add_argument("--size", default="1200,900")
    a = p.parse_args()
    if not os.path.isdir(a.folder):
        fail(f"{a.folder}: no such folder")
    try:
        width, height = (int(v) for v in a.size.split(","))
        if not (100 <= width <= 8000 and 100 <= height <= 8000):
            raise ValueError
    except ValueError:
        fail(f"--size '{a.size}': give W,H in pixels, each 100-8000")
    series = frames(a.folder)
    label = ""
    if a.time is None:
        t, disp, tau = peak_time(a.folder)
        label = f"peak {tau:.2f} kPa at {disp:.2f} mm"
    else:
        t = a.time
    at = min(series, key=lambda s: abs(s - t))
    parts = series[at]
    print(f"{PROG}: frame at t = {at:.6g} s (asked {t:.6g} s{', ' + label if label else ''})")
    try:
        import vtkmodules.all as vtk
    except ImportError:
        fail("VTK's Python module is missing (Debian: apt-get install python3-vtk9; /usr/bin/python3)")

    def read(path):
        if not os.path.isfile(path):
            fail(f"{path}: listed in scene.pvd but missing")
        readers = {".vtu": vtk.vtkXMLUnstructuredGridReader, ".pvtu": vtk.vtkXMLPUnstructuredGridReader,
                   ".vtp": vtk.vtkXMLPolyDataReader, ".pvtp": vtk.vtkXMLPPolyDataReader}
        ext = os.path.splitext(path)[1]
        if ext not in readers:
            fail(f"{path}: not a .vtu, .pvtu, .vtp or .pvtp file")
        r = readers[ext]()
        r.SetFileName(path)
        r.Update()
        return r.GetOutput()

    ren = vtk.vtkRenderer()
    ren.SetBackground(1.0, 1.0, 1.0)
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.667, 0.0)  # blue (low) to red (high)
    lut.Build()

    # Particles: spheres of their radius, translucent.
    for name, path in sorted(parts.items()):
        if not name.startswith("particles"):
            continue
        grid = read(path)
        grid.GetPointData().SetActiveScalars("radius")
        sphere = vtk.vtkSphereSource()
        sphere.SetThetaResolution(12)
        sphere.SetPhiResolution(8)
        sphere.SetRadius(1.0)
        glyph = vtk.vtkGlyph3D()
        glyph.SetInputData(grid)
        glyph.SetSourceConnection(sphere.GetOutputPort())
        glyph.SetScaleModeToScaleByScalar()
        glyph.SetScaleFactor(1.0)
        m = vtk.vtkPolyDataMapper()
        m.SetInputConnection(glyph.GetOutputPort())
        m.ScalarVisibilityOff()
        act = vtk.vtkActor()
        act.SetMapper(m)
        act.GetProperty().SetColor(0.75, 0.75, 0.78)
        act.GetProperty().SetOpacity(0.12)
        ren.AddActor(act)

    # Contact network: contacts above the mean normal force, tubes by force.
    forces = []
    nets = []
    for name, path in sorted(parts.items()):
        if name.startswith("contacts"):
            pd = read(path)
            arr = pd.GetCellData().GetArray("normal_force_magnitude")
            if arr is None:
                fail(f"{path}: no normal_force_magnitude cell array")
            forces += [arr.GetValue(i) for i in range(arr.GetNumberOfTuples())]
            nets.append(pd)
    if forces:
        mean = sum(forces) / len(forces)
        fmax = max(forces)
        lut.SetTableRange(mean, fmax)
        for pd in nets:
            pd.GetCellData().SetActiveScalars("normal_force_magnitude")
            thr = vtk.vtkThreshold()
            thr.SetInputData(pd)
            thr.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_CELLS, "normal_force_magnitude")
            thr.SetLowerThreshold(mean)
            thr.SetUpperThreshold(fmax * 1.01 + 1e-300)
            thr.SetThresholdFunction(vtk.vtkThreshold.THRESHOLD_BETWEEN)
            geo = vtk.vtkGeometryFilter()
            geo.SetInputConnection(thr.GetOutputPort())
            c2p = vtk.vtkCellDataToPointData()
            c2p.SetInputConnection(geo.GetOutputPort())
            tube = vtk.vtkTubeFilter()
            tube.SetInputConnection(c2p.GetOutputPort())
            tube.SetVaryRadiusToVaryRadiusByScalar()
            tube.SetRadius(0.06e-3)
            tube.SetRadiusFactor(6.0)
            tube.SetNumberOfSides(8)
            m = vtk.vtkPolyDataMapper()
            m.SetInputConnection(tube.GetOutputPort())
            m.SetLookupTable(lut)
            m.SetScalarRange(mean, fmax)
            m.SetScalarModeToUsePointFieldData()
            m.SelectColorArray("normal_force_magnitude")
            act = vtk.vtkActor()
            act.SetMapper(m)
            ren.AddActor(act)
        bar = vtk.vtkScalarBarActor()
        bar.SetLookupTable(lut)
        bar.SetTitle("normal force (N)")
        bar.SetNumberOfLabels(4)
        bar.SetWidth(0.08)
        bar.SetHeight(0.4)
        for prop in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
            prop.SetColor(0.1, 0.1, 0.1)
        ren.AddViewProp(bar)

    # Walls: plates and cap as surfaces, the rings faint.
    for name, path in sorted(parts.items()):
        if not name.startswith("wall_") or "pour" in name:
            continue  # the pour column is empty space by the time of the shear
        pd = read(path)
        m = vtk.vtkPolyDataMapper()
        m.SetInputData(pd)
        m.ScalarVisibilityOff()
        act = vtk.vtkActor()
        act.SetMapper(m)
        prop = act.GetProperty()
        if "plate" in name:
            prop.SetColor(0.55, 0.6, 0.7)
            prop.SetOpacity(0.9)
        else:
            prop.SetColor(0.6, 0.6, 0.6)
            prop.SetOpacity(0.06)
        ren.AddActor(act)

    text = vtk.vtkTextActor()
    text.SetInput(f"{os.path.basename(os.path.normpath(a.folder))}, t = {at:.4f} s" + (f" ({label})" if label else ""))
    text.GetTextProperty().SetColor(0.1, 0.1, 0.1)
    text.GetTextProperty().SetFontSize(22)
    text.SetPosition(12, 12)
    ren.AddViewProp(text)

    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.AddRenderer(ren)
    win.SetSize(width, height)
    # From the side, across the shear direction (x), a little from above.
    ren.ResetCamera()
    cam = ren.GetActiveCamera()
    fx, fy, fz = cam.GetFocalPoint()
    dist = cam.GetDistance()
    cam.SetPosition(fx, fy - dist, fz)
    cam.SetViewUp(0.0, 0.0, 1.0)
    cam.Elevation(15)
    cam.Azimuth(-20)
    ren.ResetCamera()
    cam.Zoom(1.3)
    ren.ResetCameraClippingRange()
    win.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.Update()
    out_dir = os.path.dirname(os.path.abspath(a.out))
    if not os.path.isdir(out_dir):
        fail(f"--out {a.out}: the folder {out_dir} does not exist")
    png = vtk.vtkPNGWriter()
    png.SetFileName(a.out)
    png.SetInputConnection(grab.GetOutputPort())
    png.Write()
    print(f"{PROG}: wrote {a.out} ({len(forces)} contacts, those above the mean force drawn)")


if __name__ == "__main__":
    main()
