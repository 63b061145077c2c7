"""Renders the standard views of a run folder to PNG with ParaView (pvbatch / pvpython).

    xvfb-run -a pvbatch scripts/render_scene.py OUTPUT_FOLDER [--time last|first|<t>]

Writes OUTPUT_FOLDER/render_particles.png (spheres coloured by speed, walls translucent)
and OUTPUT_FOLDER/render_forces.png (contact force network, line width ~ normal force).
"""
import os
import sys

from paraview.simple import (Calculator, CellDatatoPointData, ColorBy, GetActiveViewOrCreate,
                             GetAnimationScene, GetColorTransferFunction, GetScalarBar, Glyph,
                             Hide, PVDReader, Render, ResetCamera, SaveScreenshot, Show, Tube)


def dark_bar(array, view, title):
    bar = GetScalarBar(GetColorTransferFunction(array), view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.TitleColor = [0, 0, 0]
    bar.LabelColor = [0, 0, 0]


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    folder = argv[1]
    when = "last"
    if "--time" in argv:
        when = argv[argv.index("--time") + 1]
    particles = PVDReader(FileName=os.path.join(folder, "particles.pvd"))
    times = list(particles.TimestepValues) if particles.TimestepValues else [0.0]
    t = times[-1] if when == "last" else (times[0] if when == "first" else float(when))
    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = t

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [1200, 900]
    view.UseColorPaletteForBackground = 0
    view.Background = [1, 1, 1]
    view.OrientationAxesVisibility = 0

    speed = Calculator(Input=particles, ResultArrayName="speed", Function="mag(velocity)")
    spheres = Glyph(Input=speed, GlyphType="Sphere")
    spheres.ScaleArray = ["POINTS", "radius"]
    spheres.ScaleFactor = 2.0
    spheres.GlyphMode = "All Points"
    spheres.GlyphType.ThetaResolution = 16
    spheres.GlyphType.PhiResolution = 12
    sd = Show(spheres, view)
    ColorBy(sd, ("POINTS", "speed"))
    sd.RescaleTransferFunctionToDataRange(True, False)
    sd.SetScalarBarVisibility(view, True)
    dark_bar("speed", view, "speed (m/s)")

    walls_file = os.path.join(folder, "walls.pvd")
    walls = None
    if os.path.exists(walls_file):
        walls = PVDReader(FileName=walls_file)
        wd = Show(walls, view)
        wd.Opacity = 0.25
        wd.ColorArrayName = [None, ""]
        wd.DiffuseColor = [0.6, 0.6, 0.65]

    view.CameraPosition = [0.12, -0.16, 0.09]
    view.CameraFocalPoint = [0.0, 0.0, 0.01]
    view.CameraViewUp = [0, 0, 1]
    ResetCamera(view)
    Render(view)
    SaveScreenshot(os.path.join(folder, "render_particles.png"), view, ImageResolution=[1200, 900])

    contacts_file = os.path.join(folder, "contacts.pvd")
    if os.path.exists(contacts_file):
        Hide(spheres, view)
        contacts = PVDReader(FileName=contacts_file)
        tubes = Tube(Input=CellDatatoPointData(Input=contacts))
        tubes.Scalars = ["POINTS", "normal_force_magnitude"]
        tubes.VaryRadius = "By Scalar"
        tubes.Radius = 5e-5
        tubes.RadiusFactor = 6.0
        td = Show(tubes, view)
        ColorBy(td, ("POINTS", "normal_force_magnitude"))
        td.RescaleTransferFunctionToDataRange(True, False)
        td.SetScalarBarVisibility(view, True)
        dark_bar("normal_force_magnitude", view, "normal force (N)")
        Render(view)
        SaveScreenshot(os.path.join(folder, "render_forces.png"), view, ImageResolution=[1200, 900])
    print("rendered t = %g s of %s" % (t, folder))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
