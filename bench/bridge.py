# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""What the bridge recovers from JSBSim's native packets: step against smooth doublets.

The JSBSim 737 (a socket-free copy, 10000 ft, 250 kt, trimmed) flies 20 s of
doublets on aileron, elevator and rudder, once as steps and once as raised-cosine
lobes of the same amplitude, sending its FLIGHTGEAR output (60 Hz, 120 Hz frames)
to a UDP socket; every packet goes through ``BridgeSession`` (``packet_rate_hz``
60, the 737's eye point) with the sender's time as the receipt time (JSBSim runs
faster than real time here). Against JSBSim's ``forces/fb*-total-lbs /
inertia/mass-slugs`` and ``accelerations/[pqr]dot-rad_sec2`` of the frame before
each packet: rms and largest error of the cg specific force and the angular
acceleration, as fractions of the signal's spread.

Writes out_dir/bridge.json and out_dir/bridge_doublets.png;
``python -m bench.bridge --figure docs/img/bridge_737_doublets.png`` regenerates the
docs figure only.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import shutil
import sys
import tempfile
from typing import Any
import xml.etree.ElementTree as ET

import numpy as np

FT = 0.3048
DT = 1.0 / 120.0
DURATION_S = 20.0
PROPS = ('forces/fbx-total-lbs', 'forces/fby-total-lbs', 'forces/fbz-total-lbs',
         'inertia/mass-slugs', 'accelerations/pdot-rad_sec2', 'accelerations/qdot-rad_sec2',
         'accelerations/rdot-rad_sec2')


def _doublet(t: float, t0: float, amplitude: float, smooth: bool) -> float:
    tau = (t - t0) / 2.0
    if not 0.0 <= tau < 1.0:
        return 0.0
    lobe = 0.5 * (1.0 - math.cos(4.0 * math.pi * tau)) if smooth else 1.0
    return amplitude * lobe if tau < 0.5 else -amplitude * lobe


def fly(smooth: bool) -> dict[str, np.ndarray]:
    """Fly the doublets; return per packet the bridge's and JSBSim's signals and the time."""
    import jsbsim

    from motion_cueing.bridges import BridgeSession, SessionLimits
    from motion_cueing.bridges.flightgear import decode_native
    from motion_cueing.bridges.receiver import UdpReceiver

    rx = UdpReceiver('127.0.0.1', 0)
    jsbsim.FGJSBBase().debug_lvl = 0
    root = Path(jsbsim.get_default_root_dir())
    with tempfile.TemporaryDirectory(prefix='bench_bridge_') as tmp_dir:
        tmp = Path(tmp_dir)
        shutil.copytree(root / 'aircraft' / '737', tmp / 'aircraft' / '737')
        model = tmp / 'aircraft' / '737' / '737.xml'
        tree = ET.parse(model)
        for tag in ('input', 'output'):
            for element in tree.getroot().findall(tag):
                tree.getroot().remove(element)
        tree.write(model)
        (tmp / 'out.xml').write_text(f'<output name="127.0.0.1" type="FLIGHTGEAR" '
                                     f'port="{rx.address[1]}" protocol="UDP" rate="60"/>\n')
        fdm = jsbsim.FGFDMExec(str(root))
        fdm.set_debug_level(0)
        fdm.set_output_path(str(tmp))
        fdm.set_aircraft_path(str(tmp / 'aircraft'))
        fdm.load_model('737')
        fdm.set_dt(DT)
        for key, value in (('ic/lat-geod-deg', 47.0), ('ic/long-gc-deg', -122.0),
                           ('ic/terrain-elevation-ft', 0.0), ('ic/psi-true-deg', 30.0),
                           ('ic/h-sl-ft', 10000.0), ('ic/vc-kts', 250.0),
                           ('ic/gamma-deg', 0.0)):
            fdm[key] = value
        fdm.set_output_directive(str(tmp / 'out.xml'))
        fdm.run_ic()
        for i in range(2):
            fdm[f'propulsion/engine[{i}]/set-running'] = 1
        fdm['gear/gear-cmd-norm'] = 0.0
        fdm['simulation/do_simple_trim'] = 1
        eye = np.array([fdm[f'metrics/eyepoint-{a}-in'] for a in 'xyz'])
        cg = np.array([fdm[f'inertia/cg-{a}-in'] for a in 'xyz'])
        r_m = (eye - cg) * 0.0254 * np.array([-1.0, 1.0, -1.0])
        session = BridgeSession(decode_native, r_m, SessionLimits(packet_rate_hz=60.0))
        while rx.receive(0.0) is not None:
            pass  # the packet of run_ic
        rows: list[list[float]] = []
        previous: list[float] | None = None
        t0 = fdm.get_sim_time()
        while fdm.get_sim_time() - t0 < DURATION_S:
            t = fdm.get_sim_time() - t0
            fdm['fcs/aileron-cmd-norm'] = _doublet(t, 2.0, 0.5, smooth)
            fdm['fcs/elevator-cmd-norm'] = _doublet(t, 6.0, 0.3, smooth)
            fdm['fcs/rudder-cmd-norm'] = _doublet(t, 10.0, 0.5, smooth)
            fdm.run()
            props = [fdm[p] for p in PROPS]
            datagram = rx.receive(0.0)  # on this machine sendto queues it before returning
            while datagram is not None:
                t_ns = int(round((fdm.get_sim_time() - t0) * 1e9))
                out = session.process(datagram.data, datagram.sender, t_ns)
                if out is not None and previous is not None:
                    f_ref = np.array(previous[:3]) / previous[3] * FT
                    rows.append([t, *out.f_cg_body_mps2, *f_ref, *out.omega_dot_body_radps2,
                                 *previous[4:7]])
                datagram = rx.receive(0.0)
            previous = props
    rx.close()
    a = np.array(rows)
    return {'t_s': a[:, 0], 'f_bridge': a[:, 1:4], 'f_jsbsim': a[:, 4:7],
            'w_dot_bridge': a[:, 7:10], 'w_dot_jsbsim': a[:, 10:13]}


def errors(run: dict[str, np.ndarray]) -> dict[str, Any]:
    """Return rms and largest error per axis as fractions of the JSBSim signal's spread."""
    out: dict[str, Any] = {'packets': int(run['t_s'].size)}
    for name in ('f', 'w_dot'):
        ref, got = run[f'{name}_jsbsim'], run[f'{name}_bridge']
        spread = np.ptp(ref, axis=0)
        err = np.abs(got - ref)
        out[f'{name}_spread'] = spread.round(4).tolist()
        rms = np.sqrt(np.mean(err ** 2, axis=0))
        out[f'{name}_rms_fraction'] = (rms / spread).round(4).tolist()
        out[f'{name}_max_fraction'] = (err.max(axis=0) / spread).round(4).tolist()
    return out


def plot(runs: dict[str, dict[str, np.ndarray]], path: Path) -> None:
    """Write the figure: cg f_y and angular acceleration p_dot, bridge against JSBSim."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    window = (9.5, 12.5)  # the rudder doublet: yaw acceleration times the 13.5 m arm
    for row, (label, run) in enumerate(runs.items()):
        t = run['t_s']
        inside = (t >= window[0]) & (t <= window[1])
        for col, (key, axis, unit) in enumerate((('f', 1, 'cg specific force f_y [m/s^2]'),
                                                 ('w_dot', 2, 'yaw acceleration [rad/s^2]'))):
            ax = axes[row, col]
            ref, got = run[f'{key}_jsbsim'][:, axis], run[f'{key}_bridge'][:, axis]
            ax.plot(t, ref, color='0.3', lw=2.2, label='JSBSim (frame before the packet)')
            ax.plot(t, got, color='tab:red', lw=1.0, label='bridge (from the 60 Hz packets)')
            lo = min(ref[inside].min(), got[inside].min())
            hi = max(ref[inside].max(), got[inside].max())
            ax.set_xlim(*window)
            ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
            ax.set_title(f'{label} rudder doublet', fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    axes[0, 0].legend(loc='lower left', fontsize=8)
    fig.suptitle('JSBSim 737, native FDM packets through flight_bridge_node\'s core: '
                 'steps of the angular acceleration cannot be recovered from 60 Hz rates',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(out_dir: Path) -> dict[str, Any]:
    """Run both flights; write bridge.json and bridge_doublets.png into ``out_dir``."""
    runs = {'step': fly(smooth=False), 'raised-cosine': fly(smooth=True)}
    result: dict[str, Any] = {name: errors(r) for name, r in runs.items()}
    plot(runs, out_dir / 'bridge_doublets.png')
    result['figures'] = ['bridge_doublets.png']
    result['smooth_f_rms_fraction_max'] = max(result['raised-cosine']['f_rms_fraction'])
    result['step_f_max_fraction_max'] = max(result['step']['f_max_fraction'])
    (out_dir / 'bridge.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--figure':
        plot({'step': fly(False), 'raised-cosine': fly(True)}, Path(sys.argv[2]))
    elif len(sys.argv) <= 2:
        out = Path(sys.argv[1]) if len(sys.argv) == 2 else Path('out/bench')
        out.mkdir(parents=True, exist_ok=True)
        print(json.dumps(run(out), indent=2))
    else:
        print('usage: python -m bench.bridge [OUT_DIR] | --figure PNG')
