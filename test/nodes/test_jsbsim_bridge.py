# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A real client: standalone JSBSim flies the 737 into the bridge, the cueing and the platform.

The JSBSim 737 (the jsbsim package's FGFDMExec, a run-time copy of the model without
its socket ``<input>``) sends FlightGear native-FDM packets by its own
``FLIGHTGEAR`` output directive (set before ``run_ic()``) to a running
``flight_bridge_node`` process, at real-time pace (a sleep per 120 Hz step), while
it flies raised-cosine doublets on aileron, elevator and rudder: smooth inputs,
because steps of the angular acceleration cannot be recovered from 60 Hz rates.
``cueing_node`` and ``platform_sim_node`` answer, ``bag_recorder`` records
everything, and ``workspace_limits_report`` reports on the bag.

Expectations are JSBSim's own properties of the frame each packet was sent in
(matched by time: the bridge stamps the kernel's receive time, the test records the
wall clock around each ``fdm.run()``): ``accelerations/a-pilot-*-ft_sec2`` for the
pilot's specific force, ``velocities/[pqr]-rad_sec`` for the body rates,
``forces/fb[xyz]-total-lbs / inertia/mass-slugs`` for the cg specific force and
``accelerations/[pqr]dot-rad_sec2`` for the angular acceleration, both of the frame
before (JSBSim's a-pilot uses the previous frame's accelerations; the bridge's
backward difference is centred there too).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

from nodes_harness import read_bag, stamp_ns
import numpy as np
import pytest

BIN = Path(sys.executable).parent
FT = 0.3048
IN = 0.0254
DT = 1.0 / 120.0
FLIGHT_S = 12.5
PROPS = ('accelerations/a-pilot-x-ft_sec2', 'accelerations/a-pilot-y-ft_sec2',
         'accelerations/a-pilot-z-ft_sec2', 'velocities/p-rad_sec', 'velocities/q-rad_sec',
         'velocities/r-rad_sec', 'forces/fbx-total-lbs', 'forces/fby-total-lbs',
         'forces/fbz-total-lbs', 'inertia/mass-slugs', 'accelerations/pdot-rad_sec2',
         'accelerations/qdot-rad_sec2', 'accelerations/rdot-rad_sec2', 'attitude/phi-rad',
         'attitude/theta-rad', 'attitude/psi-rad')

jsbsim = pytest.importorskip('jsbsim')


def doublet(t, t0, amplitude, period_s=2.0):
    """Return a raised-cosine doublet: a smooth positive lobe, then a negative one."""
    tau = (t - t0) / period_s
    if not 0.0 <= tau < 1.0:
        return 0.0
    lobe = 0.5 * (1.0 - math.cos(4.0 * math.pi * tau))
    return amplitude * lobe if tau < 0.5 else -amplitude * lobe


def make_737(tmp, port):
    """Return an FGFDMExec of the 737 (socket-free copy) sending native FDM to ``port``."""
    jsbsim.FGJSBBase().debug_lvl = 0
    root = Path(jsbsim.get_default_root_dir())
    shutil.copytree(root / 'aircraft' / '737', tmp / 'aircraft' / '737')
    model = tmp / 'aircraft' / '737' / '737.xml'
    tree = ET.parse(model)
    for tag in ('input', 'output'):  # the model opens TCP/UDP servers on every interface
        for element in tree.getroot().findall(tag):
            tree.getroot().remove(element)
    tree.write(model)
    directive = tmp / 'flightgear_out.xml'
    directive.write_text(f'<?xml version="1.0"?>\n<output name="127.0.0.1" type="FLIGHTGEAR" '
                         f'port="{port}" protocol="UDP" rate="60"/>\n')
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_output_path(str(tmp))
    fdm.set_aircraft_path(str(tmp / 'aircraft'))
    assert fdm.load_model('737')
    fdm.set_dt(DT)
    for key, value in (('ic/lat-geod-deg', 47.0), ('ic/long-gc-deg', -122.0),
                       ('ic/terrain-elevation-ft', 0.0), ('ic/psi-true-deg', 30.0),
                       ('ic/h-sl-ft', 10000.0), ('ic/vc-kts', 250.0), ('ic/gamma-deg', 0.0)):
        fdm[key] = value
    assert fdm.set_output_directive(str(directive))  # before run_ic, or nothing is sent
    assert fdm.run_ic()
    for i in range(2):
        fdm[f'propulsion/engine[{i}]/set-running'] = 1
    fdm['gear/gear-cmd-norm'] = 0.0
    fdm['simulation/do_simple_trim'] = 1
    return fdm


def pilot_position_m(fdm):
    """Return the eye point from the cg, body FRD, m (structural x aft, y right, z up, in)."""
    eye = np.array([fdm[f'metrics/eyepoint-{a}-in'] for a in 'xyz'])
    cg = np.array([fdm[f'inertia/cg-{a}-in'] for a in 'xyz'])
    d = (eye - cg) * IN
    return [float(-d[0]), float(d[1]), float(-d[2])]


def fly(fdm, seconds):
    """Fly doublets at real-time pace; return per frame (t_before_ns, t_after_ns, props)."""
    frames = []
    wall0, sim0 = time.monotonic(), fdm.get_sim_time()
    while fdm.get_sim_time() - sim0 < seconds:
        t = fdm.get_sim_time() - sim0
        # after 2.5 s: the bridge's packet-period estimate averages over 2 s first
        fdm['fcs/aileron-cmd-norm'] = doublet(t, 2.5, 0.5) + doublet(t, 10.0, -0.3)
        fdm['fcs/elevator-cmd-norm'] = doublet(t, 5.0, 0.3)
        fdm['fcs/rudder-cmd-norm'] = doublet(t, 7.5, 0.5)
        before = time.time_ns()
        fdm.run()  # the packet of this frame (every second one) is sent at its end
        after = time.time_ns()
        frames.append((before, after, [fdm[p] for p in PROPS]))
        delay = wall0 + (fdm.get_sim_time() - sim0) - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return frames


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture(scope='module')
def flight(tmp_path_factory):
    """Fly the 737 through the bridge, the cueing node and the platform; record; report."""
    from domain_coordinator import domain_id
    import rclpy
    from rclpy.node import Node

    from motion_cueing.nodes.sim import remove_orphaned_shm, shm_files

    tmp = tmp_path_factory.mktemp('jsbsim_bridge')
    port = _free_port()
    fdm = make_737(tmp, port)  # run_ic sends one packet before the bridge listens
    r_m = pilot_position_m(fdm)
    shm = shm_files()
    with domain_id() as domain:  # (it retries its body on an OSError: none may escape)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', MPLBACKEND='Agg')
        params = str(Path(__file__).resolve().parents[2] / 'config' / 'motion_cueing.yaml')
        commands = {
            'bag_recorder': [str(tmp / 'bag'), '--topics', 'aircraft/imu',
                             'aircraft/angular_acceleration', 'aircraft/pilot_specific_force',
                             'motion/actuator_command', 'motion/platform_command',
                             'motion/actuator_feedback', 'motion/diagnostics/cueing_state',
                             'motion/diagnostics/tilt_target', 'motion/diagnostics/bridge'],
            # JSBSim sends at its directive's fixed rate: told so, the bridge differences
            # the rates over exactly 1/60 s even when this loaded machine delays the
            # sender (docs/bridges.md); the estimate from the receipts is tested apart.
            'flight_bridge_node': ['--ros-args', '-p', f'port:={port}', '-p',
                                   'packet_rate_hz:=60.0',
                                   '-p', 'pilot_position_m:=[%r,%r,%r]' % tuple(r_m),
                                   '-p', 'diagnostics_period_s:=0.5'],
            'cueing_node': ['--ros-args', '--params-file', params, '-p', 'rate_hz:=60.0'],
            'platform_sim_node': ['--ros-args', '--params-file', params,
                                  '-p', 'rate_hz:=60.0'],
        }
        started = time.monotonic()
        procs: dict[str, subprocess.Popen] = {}
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain)
        watcher = Node('test_jsbsim_watcher', context=ctx)
        try:
            for name, args in commands.items():
                with open(tmp / f'{name}.log', 'w') as log:
                    procs[name] = subprocess.Popen([str(BIN / name), *args], env=env,
                                                   stdout=subprocess.DEVNULL, stderr=log)
            end = time.monotonic() + 120.0
            while not (watcher.count_subscribers('aircraft/imu') >= 2  # cueing, recorder
                       and watcher.count_subscribers('motion/actuator_feedback') >= 1
                       and watcher.count_publishers('motion/actuator_feedback') >= 1
                       and watcher.count_subscribers('motion/diagnostics/bridge') >= 1):
                assert time.monotonic() < end, 'nodes did not connect: ' + ' '.join(
                    (tmp / f'{n}.log').read_text()[-300:] for n in procs)
                assert all(p.poll() is None for p in procs.values())
                time.sleep(0.1)
            time.sleep(0.5)  # the first messages after a match can be lost
            t_start = time.time_ns()
            connected_s = time.monotonic() - started
            frames = fly(fdm, FLIGHT_S)
            flown_s = (time.time_ns() - t_start) * 1e-9
            time.sleep(1.0)  # the cueing node begins to settle once the packets stop
        except OSError as exc:  # domain_id() would swallow it and run this body again
            raise AssertionError(f'cannot run the nodes: {exc}') from None
        finally:
            watcher.destroy_node()
            rclpy.try_shutdown(context=ctx)
            for name in ('flight_bridge_node', 'cueing_node', 'platform_sim_node',
                         'bag_recorder'):  # the recorder last: it closes the bag
                if name not in procs:
                    continue
                procs[name].send_signal(signal.SIGINT)
                try:
                    procs[name].wait(timeout=30)
                except subprocess.TimeoutExpired:
                    procs[name].kill()
                    procs[name].wait()
            remove_orphaned_shm(shm)
    logs = {name: (tmp / f'{name}.log').read_text() for name in procs}
    for name, proc in procs.items():
        assert 'Traceback' not in logs[name], logs[name]
    t0 = time.monotonic()
    report = subprocess.run([str(BIN / 'workspace_limits_report'), str(tmp / 'bag'), '--out',
                             str(tmp / 'report'), '--quiet'], env=env, capture_output=True,
                            text=True, timeout=300)
    gap_ms = np.max(np.diff([f[1] for f in frames])) * 1e-6
    print(f'nodes connected after {connected_s:.1f} s; {FLIGHT_S} s flown in {flown_s:.2f} s '
          f'(longest pause between two frames {gap_ms:.0f} ms); report '
          f'{time.monotonic() - t0:.1f} s')
    return {'frames': frames, 'pilot_position_m': r_m, 'bag': read_bag(tmp / 'bag'),
            'report': report, 'report_dir': tmp / 'report', 't_start_ns': t_start,
            'logs': logs, 'longest_pause_ms': gap_ms}


def _vectors(msgs):
    return np.array([[m.vector.x, m.vector.y, m.vector.z] for _, m in msgs])


def _matched(flight):
    """Return the bridge's messages with the index of the JSBSim frame each packet left."""
    bag = flight['bag']
    frames = flight['frames']
    before = np.array([f[0] for f in frames])
    after = np.array([f[1] for f in frames])
    imu = [m for _, m in bag['/aircraft/imu']]
    stamps = np.array([stamp_ns(m) for m in imu])
    k = np.searchsorted(before, stamps) - 1  # the last run() begun before the receipt
    inside = (k >= 1) & (stamps <= after[np.clip(k, 0, None)] + 2_000_000)
    return imu, stamps, k, inside


def test_pilot_position_is_the_737_eye_point(flight):
    # 737: eye point (80, -30, 70) in, cg near (610.8, 0, -35.1) in (structural axes)
    np.testing.assert_allclose(flight['pilot_position_m'], (13.48, -0.762, -2.669), atol=0.01)


def test_the_bridge_reproduces_jsbsims_own_properties(flight):
    bag = flight['bag']
    frames = flight['frames']
    imu, stamps, k, inside = _matched(flight)
    sent = len(frames) // 2  # a packet every second 120 Hz frame
    in_flight = stamps > flight['t_start_ns']
    print(f'{in_flight.sum()} messages of the flight for {sent} packets sent; '
          f'{inside.sum()} matched to a frame')
    assert inside[in_flight].mean() > 0.99  # every message is one JSBSim frame's packet
    assert in_flight.sum() >= 0.95 * sent, (in_flight.sum(), sent)
    k, imu_msgs = k[inside], [m for m, ok in zip(imu, inside) if ok]
    props = np.array([f[2] for f in frames])
    pilot = {stamp_ns(m): m for _, m in bag['/aircraft/pilot_specific_force']}
    acc = {stamp_ns(m): m for _, m in bag['/aircraft/angular_acceleration']}
    f_pilot = np.array([[pilot[stamp_ns(m)].vector.x, pilot[stamp_ns(m)].vector.y,
                         pilot[stamp_ns(m)].vector.z] for m in imu_msgs])
    w_dot = np.array([[acc[stamp_ns(m)].vector.x, acc[stamp_ns(m)].vector.y,
                       acc[stamp_ns(m)].vector.z] for m in imu_msgs])
    w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                  for m in imu_msgs])
    f_cg = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                      m.linear_acceleration.z] for m in imu_msgs])
    # Exact quantities (float32 on the wire): pilot specific force and body rates.
    np.testing.assert_allclose(f_pilot, props[k, 0:3] * FT, rtol=2e-7, atol=1e-6)
    np.testing.assert_allclose(w, props[k, 3:6], atol=2e-7)
    # Derived ones against the frame before, to a few percent of the signal's spread.
    f_ref = props[k - 1, 6:9] / props[k - 1, 9:10] * FT
    wd_ref = props[k - 1, 10:13]
    for name, got, ref in (('f_cg', f_cg, f_ref), ('omega_dot', w_dot, wd_ref)):
        err = np.abs(got - ref)
        spread = np.ptp(ref, axis=0)
        rms = np.sqrt(np.mean(err ** 2, axis=0))
        print(f'{name}: spread {spread}, rms error {rms}, max error {err.max(axis=0)}')
        assert np.all(rms < 0.02 * spread), (name, rms, spread)
        assert np.all(err.max(axis=0) < 0.08 * spread), (name, err.max(axis=0), spread)
    assert np.ptp(f_ref[:, 1]) > 1.0 and np.ptp(wd_ref[:, 0]) > 0.2  # real manoeuvres
    # The lever arm mattered: the pilot's specific force differs from the cg's.
    assert np.max(np.abs(f_pilot - f_ref)) > 1.0
    # Orientation: the 737's Euler angles (ZYX) as a quaternion, covariance 0.
    from motion_cueing.nodes.msgs import euler_from_quaternion_xyzw

    rpy = np.array([euler_from_quaternion_xyzw([m.orientation.x, m.orientation.y,
                                                m.orientation.z, m.orientation.w])
                    for m in imu_msgs])
    yaw_err = (rpy[:, 2] - props[k, 15] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(rpy[:, :2], props[k, 13:15], atol=1e-6)
    assert np.max(np.abs(yaw_err)) < 1e-6
    assert all(m.orientation_covariance[0] == 0.0 for m in imu_msgs)
    # The bridge's last diagnostics (up to diagnostics_period_s before the end).
    diag = bag['/motion/diagnostics/bridge'][-1][1].status[0]
    values = {kv.key: kv.value for kv in diag.values}
    assert 0.8 * len(imu) < int(values['published']) <= len(imu)
    assert values['rejected'] == '0' and values['errors'] == '0'
    assert float(values['packet_period_s']) == pytest.approx(1 / 60, abs=1e-6)


def test_end_to_end_jsbsim_bridge_cueing_platform_recorded_and_reported(flight):
    bag = flight['bag']
    imu = [stamp_ns(m) for _, m in bag['/aircraft/imu']]
    commands = bag['/motion/actuator_command']
    feedback = bag['/motion/actuator_feedback']
    command_stamps = {stamp_ns(m) for _, m in commands}
    # The cueing node answered every sample, unless this machine paused the sender or
    # the cueing node for longer than its stale timeout (0.5 s): it then settles,
    # continuing the input's time line, and rejects the late samples stamped before its
    # settle (docs/nodes.md); that is a second stale event beside the one at the end.
    unanswered = set(imu) - command_stamps
    state = bag['/motion/diagnostics/cueing_state'][-1][1].status[0]
    values = {kv.key: kv.value for kv in state.values}
    if unanswered:
        print(f"{len(unanswered)} samples unanswered after {values['stale_events']} stale "
              f"events; longest pause of the sender {flight['longest_pause_ms']:.0f} ms")
        assert int(values['stale_events']) >= 2
        assert len(unanswered) <= int(values['rejected_stamp'])
        assert len(unanswered) < 0.1 * len(imu)
    assert values['rejected_non_finite'] == values['rejected_implausible'] == '0'
    assert len(commands) > len(imu)  # and began to settle after the packets stopped
    assert {stamp_ns(m) for _, m in feedback} == command_stamps  # the platform followed
    stroke = 0.762
    ext = np.array([m.position for _, m in feedback])
    assert np.all(np.abs(ext) <= stroke) and np.ptp(ext, axis=0).max() > 0.01
    report = flight['report']
    assert report.returncode == 0, report.stderr
    summary = json.loads((flight['report_dir'] / 'summary.json').read_text())
    assert summary['samples_used'] >= 0.95 * len(feedback)
    assert (flight['report_dir'] / 'report.md').is_file()
    assert (flight['report_dir'] / 'trajectory_limits.png').stat().st_size > 0
