#!/usr/bin/python3
"""The peer of ablate_bench_render's named head-CT case, measured on the same machine.

Renders a CT with VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper: shaded, linear
interpolation, unit sample distance) at 512x512 with the framing and transfer functions of
BM_HeadCt_Cranium_* (tests/bench/render_bench_scenes.hpp, engine/render/transfer.cpp), and
prints frames per second per transfer function and thread count. Optional: it needs Debian's
python3-vtk9 and a display (run it under xvfb-run); nothing in the build or tests uses it.

  build/release/app/ablate convert data/Cranium.inv3 /tmp/cranium.nii
  xvfb-run -a /usr/bin/python3 tests/bench/vtk_peer.py /tmp/cranium.nii

Run it interleaved with ablate_bench_render --benchmark_filter=HeadCt: on a shared machine
only numbers taken side by side compare.
"""
import argparse
import math
import time

import vtk


def transfer(opaque):
    # ablate's baseline maps HU -500..-300 to density 0..1; its opacity ramps from density
    # 0.3 to 0.5, i.e. HU -440 to -400, up to 1 (opaque) or 0.1 (semi-transparent).
    op = vtk.vtkPiecewiseFunction()
    op.AddPoint(-3024, 0.0)
    op.AddPoint(-440, 0.0)
    op.AddPoint(-400, 1.0 if opaque else 0.1)
    op.AddPoint(3071, 1.0 if opaque else 0.1)
    col = vtk.vtkColorTransferFunction()
    for hu, rgb in [(-1000, (0, 0, 0)), (-400, (0.75, 0.45, 0.35)), (0, (0.85, 0.55, 0.45)),
                    (80, (0.8, 0.3, 0.25)), (250, (0.95, 0.85, 0.7)), (1200, (1, 1, 0.95))]:
        col.AddRGBPoint(hu, *rgb)
    return op, col


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ct", help="CT as .nii (ablate convert writes one)")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--png", help="write each transfer function's last frame to PNG<name>.png")
    args = ap.parse_args()

    reader = vtk.vtkNIFTIImageReader()
    reader.SetFileName(args.ct)
    reader.Update()
    img = reader.GetOutput()
    if img.GetPointData().GetScalars() is None:
        # VTK 9.1's NRRD reader puts ITK's NRRD samples on cells: move them to points, one
        # per voxel centre, as ITK and ablate read them.
        cells = img.GetCellData().GetScalars()
        pts = vtk.vtkImageData()
        pts.SetDimensions(*[d - 1 for d in img.GetDimensions()])
        pts.SetSpacing(img.GetSpacing())
        pts.SetOrigin(*[o + 0.5 * h for o, h in zip(img.GetOrigin(), img.GetSpacing())])
        pts.GetPointData().SetScalars(cells)
        img = pts
    print("CT", img.GetDimensions(), "spacing", img.GetSpacing(), flush=True)

    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(512, 512)
    ren = vtk.vtkRenderer()
    ren.SetBackground(0, 0, 0)
    win.AddRenderer(ren)

    # Framing as render::Camera::framing: the bounding sphere fills the 30 degree field of
    # view, looking from the front (anterior) to the back, superior up. VTK's NIfTI reader
    # keeps the file's RAS rows, so LPS +y (ablate's view direction) is VTK's -y here.
    b = img.GetBounds()
    lo, hi = (b[0], b[2], b[4]), (b[1], b[3], b[5])
    centre = [0.5 * (lo[i] + hi[i]) for i in range(3)]
    radius = 0.5 * math.dist(lo, hi)
    dist = radius / math.sin(math.radians(15.0))
    cam = ren.GetActiveCamera()
    cam.SetFocalPoint(*centre)
    cam.SetPosition(centre[0], centre[1] + dist, centre[2])
    cam.SetViewUp(0, 0, 1)
    cam.SetViewAngle(30.0)
    ren.ResetCameraClippingRange()

    for name, opaque in [("opaque", True), ("semi_transparent", False)]:
        op, col = transfer(opaque)
        prop = vtk.vtkVolumeProperty()
        prop.SetScalarOpacity(op)
        prop.SetColor(col)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOn()
        prop.SetScalarOpacityUnitDistance(1.0)
        for threads in args.threads:
            mapper = vtk.vtkFixedPointVolumeRayCastMapper()
            mapper.SetInputData(img)
            mapper.SetNumberOfThreads(threads)
            mapper.AutoAdjustSampleDistancesOff()
            mapper.LockSampleDistanceToInputSpacingOff()
            mapper.SetSampleDistance(1.0)
            mapper.SetImageSampleDistance(1.0)
            vol = vtk.vtkVolume()
            vol.SetMapper(mapper)
            vol.SetProperty(prop)
            ren.RemoveAllViewProps()
            ren.AddVolume(vol)
            win.Render()  # gradients and tables are built once, outside the timing
            t0 = time.perf_counter()
            for _ in range(args.frames):
                cam.Modified()
                win.Render()
            dt = (time.perf_counter() - t0) / args.frames
            if args.png:
                grab = vtk.vtkWindowToImageFilter()
                grab.SetInput(win)
                grab.ReadFrontBufferOff()
                png = vtk.vtkPNGWriter()
                png.SetInputConnection(grab.GetOutputPort())
                png.SetFileName(f"{args.png}{name}.png")
                png.Write()
            print(f"VTK_HeadCt_{name}/{threads} {dt * 1e3:.1f} ms frames_per_s={1.0 / dt:.2f}",
                  flush=True)


if __name__ == "__main__":
    main()
