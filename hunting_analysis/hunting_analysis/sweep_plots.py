"""Design charts of a sweep result (``hunting sweep plot``, docs/sweeps.md); matplotlib (Agg),
PNG + SVG, no ROS.

One figure per speed quantity present (``v_nl_kmh``, ``v_h_kmh``, ``v_dec_kmh``): filled
contours over two numeric axes (x, y), one panel per value of a third axis (e.g. tau; a
fourth and further axes are reduced by their worst case, the minimum, and the title says
so). On every panel the region where the speed is at least ``required x (1 + margin)`` is
hatched and outlined: the gains stable at the operating speed with the margin. A further
figure shows the actuator force (``force_kN_fold``, the peak force on the cycle at the fold)
where the result has it.
"""

from __future__ import annotations

import math
import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import save  # noqa: E402
from .sweep import read_results  # noqa: E402

__all__ = ['sweep_charts', 'grid_of']

LABELS = {'v_nl_kmh': 'nonlinear critical speed V_nl [km/h]',
          'v_h_kmh': 'linear critical speed V_H [km/h]',
          'v_dec_kmh': 'critical speed by deceleration [km/h]',
          'force_kN_fold': 'peak actuator force on the cycle at the fold [kN]'}
UNITS = {'k1': 'N/m', 'c1': 'N s/m', 'k2': 'N/m^2', 'k3': 'N/m^3', 'c3': 'N s^3/m^3',
         'tau': 's', 'lag': 's', 'F_max': 'N'}


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def grid_of(rows: list, key: str, x: str, y: str, fixed: dict, reduce_axes: list):
    """(xs, ys, Z) of quantity ``key`` on the x-y grid for the given fixed axis values, the
    other axes reduced by their minimum (the worst case), NaN where missing or failed."""
    xs = sorted({r[x] for r in rows})
    ys = sorted({r[y] for r in rows})
    Z = np.full((len(ys), len(xs)), np.nan)
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    for r in rows:
        if any(r[k] != v for k, v in fixed.items()):
            continue
        v = r.get(key)
        v = math.nan if v is None else float(v)
        j, i = iy[r[y]], ix[r[x]]
        if reduce_axes and not math.isnan(Z[j, i]):
            Z[j, i] = min(Z[j, i], v) if not math.isnan(v) else Z[j, i]
        else:
            Z[j, i] = v
    return np.array(xs, float), np.array(ys, float), Z


def sweep_charts(result: str, out_dir: str | None = None, *, x: str | None = None,
                 y: str | None = None, panel: str | None = None, required_kmh: float = 350.0,
                 margin: float = 0.1) -> list:
    """Write the charts (see the module docstring); returns the file paths."""
    table, spec = read_results(result)
    rows = table.to_pylist()
    if not rows:
        raise ValueError(f'{result}: the result has no points')
    axes = list(spec['axes'])
    numeric = [a for a in axes if _numeric([r[a] for r in rows]) and len(spec['axes'][a]) > 1]
    x = x or (numeric[0] if numeric else None)
    y = y or (next((a for a in numeric if a != x), None))
    for name, v in (('--x', x), ('--y', y), ('--panel', panel)):
        if v is not None and v not in axes:
            raise ValueError(f'{name} {v}: not an axis of the sweep (axes: {", ".join(axes)})')
    if x is None or y is None or x == y:
        raise ValueError(f'the charts need two numeric axes with two or more values each '
                         f'(axes: {", ".join(axes)}); give --x and --y')
    if panel is None:
        panel = next((a for a in axes if a not in (x, y)), None)
    if panel in (x, y):
        raise ValueError(f'--panel {panel}: must differ from --x and --y')
    reduce_axes = [a for a in axes if a not in (x, y, panel)]
    panels = spec['axes'][panel] if panel else [None]
    out_dir = out_dir or (result if os.path.isdir(result) else os.path.dirname(result) or '.')
    need = required_kmh * (1 + margin)
    files = []
    for key in ('v_nl_kmh', 'v_h_kmh', 'v_dec_kmh', 'force_kN_fold'):
        if key not in table.column_names:
            continue
        vals = np.array([np.nan if r[key] is None else r[key] for r in rows], float)
        if not np.any(np.isfinite(vals)):
            continue
        n = len(panels)
        ncol = min(n, 3)
        nrow = math.ceil(n / ncol)
        fig, axs = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 4.0 * nrow), squeeze=False,
                                layout='constrained')
        lo, hi = np.nanmin(vals), np.nanmax(vals)
        levels = np.linspace(lo, hi if hi > lo else lo + 1.0, 13)
        cs = None
        for k, pv in enumerate(panels):
            ax = axs[k // ncol][k % ncol]
            fixed = {panel: pv} if panel else {}
            xs, ys, Z = grid_of(rows, key, x, y, fixed, reduce_axes)
            if len(xs) < 2 or len(ys) < 2:
                ax.text(0.5, 0.5, 'fewer than 2 x 2 points', ha='center', transform=ax.transAxes)
                continue
            cs = ax.contourf(xs, ys, Z, levels=levels, cmap='viridis', extend='neither')
            lines = ax.contour(xs, ys, Z, levels=levels[::2], colors='k', linewidths=0.5)
            ax.clabel(lines, fmt='%.0f', fontsize=7)
            if key != 'force_kN_fold' and np.nanmax(Z) >= need:
                ok = np.where(np.isfinite(Z), Z, -np.inf) >= need
                ax.contourf(xs, ys, ok.astype(float), levels=[0.5, 1.5], colors='none',
                            hatches=['//'])
                ax.contour(xs, ys, ok.astype(float), levels=[0.5], colors='r',
                           linewidths=1.6)
            bad = ~np.isfinite(Z)
            if bad.any():
                X, Y = np.meshgrid(xs, ys)
                ax.plot(X[bad], Y[bad], 'x', color='0.4', ms=4)
            ax.set_xlabel(f'{x} [{UNITS.get(x, "SI")}]')
            ax.set_ylabel(f'{y} [{UNITS.get(y, "SI")}]')
            ax.set_title(f'{panel} = {pv:g} {UNITS.get(panel, "")}' if panel and
                         isinstance(pv, (int, float)) else (f'{panel} = {pv}' if panel else ''),
                         fontsize=10)
        for k in range(len(panels), nrow * ncol):
            axs[k // ncol][k % ncol].set_visible(False)
        if cs is not None:
            fig.colorbar(cs, ax=axs.ravel().tolist(), label=LABELS[key], shrink=0.9)
        title = LABELS[key]
        if key != 'force_kN_fold':
            title += (f'; hatched, red outline: >= {required_kmh:g} km/h + {margin * 100:g} % '
                      f'= {need:g} km/h')
        if reduce_axes:
            title += f'\n(worst case over {", ".join(reduce_axes)})'
        title += '; x: no result'
        fig.suptitle(title, fontsize=10)
        files += save(fig, out_dir, f'sweep-{key.replace("_kmh", "").replace("_kN", "")}')
    if not files:
        raise ValueError(f'{result}: no finite speeds to chart (every point failed or found '
                         f'no critical speed)')
    return files
