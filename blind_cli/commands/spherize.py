"""``blind spherize URDF -o OUT.urdf``: a URDF whose mesh collision geometry becomes spheres."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from blind_cli.app import app
from blind_cli.errors import BlindError


@app.command()
def spherize(
    urdf_name: str = typer.Argument(
        ..., metavar="URDF", help="a URDF whose links have mesh collision geometry (a path or package://NAME/...)"
    ),
    out: Path = typer.Option(..., "--out", "-o", help="the spherized URDF to write"),
    max_spheres: int = typer.Option(16, "--max-spheres", min=1, max=256, help="spheres per link at most"),
    tolerance: float = typer.Option(
        0.01,
        "--tolerance",
        min=0.0,
        max=1.0,
        help="how far (m) a sphere may stick out of its link; more spheres stick out less (within --max-spheres)",
    ),
    samples: int = typer.Option(
        2000, "--samples", min=0, max=100_000, help="surface samples per link, besides its vertices"
    ),
    seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1, help="seed of the k-means splits"),
    package_path: list[Path] = typer.Option(
        [], "--package-path", "-p", help="a folder searched first for package://NAME (repeatable)"
    ),
    report: Path = typer.Option(
        None,
        "--report",
        help="also write each link's fit (JSON): spheres, vertices enclosed, how far the spheres reach out of the mesh",
    ),
) -> None:
    """Fit spheres to every mesh collision link of a URDF (the planner models robots as spheres).

    Every mesh vertex ends up inside a sphere; per link, the fewest spheres found that stick out
    of the link by at most --tolerance (more tolerance if --max-spheres would not do). Other links and everything
    else in the URDF are kept. Use OUT.urdf as the scenario's robot.urdf.
    """
    from blind_cli import spherize as sp
    from blind_cli.description import resolve_uri

    if out.exists() and out.is_dir():
        raise BlindError(f"--out {out}: is a directory, expected a file name")
    if out.suffix.lower() != ".urdf":
        raise BlindError(f"--out {out}: expected a .urdf file name")
    package_dirs = tuple(str(p) for p in package_path)
    urdf = resolve_uri(urdf_name, Path.cwd(), package_dirs)
    options = sp.Options(max_spheres=max_spheres, tolerance=tolerance, samples=samples, seed=seed)
    meshes = sp.link_meshes(urdf, package_dirs)  # every missing or unreadable mesh fails here, before any fit
    if not meshes:
        raise BlindError(f"URDF {urdf}: no link has mesh collision geometry (nothing to spherize)")

    def progress(name, fit):
        typer.echo(
            f"{name:28s} {len(fit.radii):3d} spheres, r {fit.radii.min():.3f}-{fit.radii.max():.3f} m, "
            f"stick out ≤ {100 * fit.tolerance:.1f} cm"
        )

    spheres = {name: sp.fit_link(name, meshes[name], options) for name in meshes}
    rows = {}
    for name, fit in spheres.items():
        progress(name, fit)
        if report is not None:
            rows[name] = {
                "centers": fit.centers.tolist(),
                "radii": fit.radii.tolist(),
                **sp.coverage(meshes[name], fit.centers, fit.radii).summary(),
            }
    note = (
        f"Spherized by `blind spherize` from {urdf.name} (max_spheres {max_spheres}, tolerance {tolerance:g} m, "
        f"samples {samples}, seed {seed}): mesh collision geometry replaced by spheres that hold every vertex."
    )
    text = sp.spherized_urdf(urdf, spheres, note, package_dirs)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        if report is not None:
            report.write_text(json.dumps(rows, indent=1))
    except OSError as exc:
        raise BlindError(f"{out}: cannot write: {exc.strerror or exc}") from None
    total = sum(len(f.radii) for f in spheres.values())
    typer.echo(f"{out}: {total} spheres on {len(spheres)} links")
