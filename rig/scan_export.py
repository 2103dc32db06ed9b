"""Exports of a scan's images to Gwyddion (.gwy), read back from the run file."""

from __future__ import annotations

from pathlib import Path

import h5py


def export_scan_gwy(run_path: Path, gwy_path: Path) -> list[Path]:
    """One .gwy per pass: `gwy_path` for the first, `<stem>-<pressure>Pa.gwy` for others.

    Heights in metres, real sizes from the stage positions; metadata names the run.
    """
    from rig.analysis import export_gwy

    written = []
    with h5py.File(run_path, "r", libver="latest", swmr=True) as f:
        scan = f["entry/scan"]
        for i, name in enumerate(sorted(k for k in scan if k.startswith("pass"))):
            group = scan[name]
            x, y = group["x_um"][()], group["y_um"][()]
            image_m = group["image_nm"][()].astype(float) * 1e-9
            pitch_x = (x[-1] - x[0]) / max(len(x) - 1, 1)
            pitch_y = (y[-1] - y[0]) / max(len(y) - 1, 1) if len(y) > 1 else pitch_x
            pressure = float(group.attrs["effective_pressure_pa"])
            path = (
                gwy_path
                if i == 0
                else gwy_path.with_name(
                    f"{gwy_path.stem}-{pressure:g}Pa{gwy_path.suffix or '.gwy'}"
                )
            )
            export_gwy(
                path,
                image_m,
                x_size_m=pitch_x * len(x) * 1e-6,
                y_size_m=pitch_y * len(y) * 1e-6,
                title=f"height, {'no air' if pressure == 0 else f'{pressure:g} Pa air'}",
                metadata={
                    "run_uid": str(f.attrs["run_uid"]),
                    "run_file": str(Path(run_path).resolve()),
                    "protocol": str(f.attrs["protocol"]),
                    "effective_pressure_pa": f"{pressure:g}",
                    "started_at": str(f.attrs["started_at"]),
                    "software_version": str(f.attrs["software_version"]),
                },
                x_offset_m=(x[0] - pitch_x / 2) * 1e-6,
                y_offset_m=(y[0] - pitch_y / 2) * 1e-6,
            )
            written.append(path)
    return written
