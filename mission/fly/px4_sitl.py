"""Start and stop a real PX4 SITL (SIH physics, headless) for tests and benchmarks.

The PX4 build is a folder given by the caller (tests: the ``PX4_SITL_DIR`` environment variable)
holding a ``run-sih WORKDIR [INSTANCE]`` launcher, as ``make px4_sitl`` builds wrapped by such a
script do. Each instance N listens on UDP 14580+N (API link; PX4 sends to 127.0.0.1:14540+N)
and 18570+N (GCS link; PX4 sends to 127.0.0.1:14550), and keeps ``px4_lock-N`` / ``px4-sock-N``
in the system temporary directory. :class:`Px4Sitl` picks a free instance, starts PX4 in a fresh
work directory, waits for its console to report startup, and always stops it and removes its
lock and socket files, bounded in time.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from mission.core.errors import MissionError

log = logging.getLogger(__name__)

ENV_DIR = "PX4_SITL_DIR"
API_LISTEN_BASE = 14580  # PX4 listens here (+N) on its API / offboard link
API_REMOTE_BASE = 14540  # and sends to 127.0.0.1:14540+N
GCS_LISTEN_BASE = 18570
GCS_REMOTE = 14550
INSTANCES = range(10)
# Ports every instance opens (+N): API, GCS, camera, gimbal, SIH display, and the client ports.
_PORT_BASES = (14580, 18570, 14280, 13030, 19450, 14540)

# SIH set to the paper's quadrotor (0.5 kg, inertia diag(2.93, 2.32, 4)e-3 kg m^2, arm 0.15 m,
# per-motor max thrust k_F n_max^2 = 2.45 N, max torque 0.06 N m, linear drag 0.08 N/(m/s));
# the same values as the PX4 SITL folder's paper-quad.env, kept here so the project does not
# read that folder at run time.
PAPER_QUAD_PARAMS: dict[str, float] = {
    "SIH_MASS": 0.5, "SIH_IXX": 0.00293, "SIH_IYY": 0.00232, "SIH_IZZ": 0.004,
    "SIH_L_ROLL": 0.15, "SIH_L_PITCH": 0.15, "SIH_T_MAX": 2.45, "SIH_Q_MAX": 0.06,
    "SIH_KDV": 0.08,
}

# SIH without its range finder: SIH_DISTSNSR_OVR beyond +-10000 stops SIH
# publishing its own (PX4 02e73e3b simulator_sih/sih.cpp:230). SIH's is unphysical at touchdown:
# its ground pushes back only once thrust is below weight (sih.cpp:518), so the vehicle sinks
# 0-0.6 m below the ground plane, and the range finder then reads that negative distance
# (sih.cpp:678), which EKF2 rejects as out of range (ekf2 sensor_range_finder.cpp:117). EKF2 had
# made the range finder its height reference below 3.5 m (conditional range aid,
# range_height_control.cpp:202) and keeps its terrain estimate "valid" (terrain_control.cpp:131):
# the height estimate then drifts on GNSS and baro biases, and the land detector, which needs
# dist_bottom < 1 m whenever that is valid (MulticopterLandDetector.cpp:250, :315), waits. CI:
# the substation's NAV_LAND, estimate 1.8 m up, no "Landing detected" in 50 s. Measured on this
# SITL (x5, ULog ground truth): with it, the vehicle sank below the plane in all of 65
# landings, "Landing detected" came 1.3-7.3 s after touchdown in 64 (the estimate rising up to
# 0.85 m with dist_bottom still valid) and never in one (the estimate 1.7 m up, dist_bottom
# "valid" at 1.1-2.0 m: the CI case); without it, 1.0-3.5 s in 60, 0 stuck (and the PX4 tier's
# flights). A real range finder does not read a negative distance;
# a landing PX4 does not detect on a real vehicle is the flight client's to handle
# (mission/fly/landingwatch.py, tested without PX4).
SIH_NO_RANGE_FINDER: dict[str, float] = {"SIH_DISTSNSR_OVR": -10001.0}


class Px4SitlError(MissionError, RuntimeError):
    """PX4 SITL could not be started (missing launcher, no free instance, no startup)."""


def udp_port_free(port: int, host: str = "0.0.0.0") -> bool:
    """True when UDP ``port`` can be bound on ``host`` (PX4 binds its ports on every interface)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind((host, port))
    except OSError:
        return False
    finally:
        s.close()
    return True


def instance_free(n: int) -> bool:
    """True when no PX4 lock for instance ``n`` is held and its ports are free."""
    tmp = Path(tempfile.gettempdir())
    if (tmp / f"px4_lock-{n}").exists() and not _stale_lock(tmp / f"px4_lock-{n}"):
        return False
    return all(udp_port_free(b + n) for b in _PORT_BASES)


def _stale_lock(path: Path) -> bool:
    """A lock file whose PX4 is gone (killed with SIGKILL) can be removed."""
    try:
        import fcntl  # lazy: POSIX only
        with open(path, "a") as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(f, fcntl.LOCK_UN)
        return True
    except OSError:
        return False


@dataclass
class Px4Sitl:
    """One PX4 SITL process. Use as a context manager; ``api_url`` is what a client binds.

    ``home_lat_deg`` / ``home_lon_deg`` / ``home_alt_m``: where the vehicle boots (AMSL).
    ``params``: PX4 parameters set at boot (``PX4_PARAM_<NAME>``), e.g. :data:`PAPER_QUAD_PARAMS`.
    ``speed_factor``: PX4_SIM_SPEED_FACTOR (PX4 runs that many times real time).
    """

    sitl_dir: Path
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    params: dict[str, float] = field(default_factory=dict)
    speed_factor: float | None = None
    instance: int | None = None
    start_timeout_s: float = 30.0
    workdir: Path | None = None
    proc: subprocess.Popen | None = None
    _own_workdir: bool = False

    @classmethod
    def from_env(cls, **kw) -> Px4Sitl:
        """From ``$PX4_SITL_DIR``; Px4SitlError when unset or without ``run-sih``."""
        d = os.environ.get(ENV_DIR)
        if not d:
            raise Px4SitlError(f"{ENV_DIR} is not set: point it at a PX4 SITL folder with run-sih")
        return cls(Path(d), **kw)

    @property
    def api_url(self) -> str:
        """pymavlink URL to bind for the API link: ``udpin:127.0.0.1:14540+N``."""
        assert self.instance is not None
        return f"udpin:127.0.0.1:{API_REMOTE_BASE + self.instance}"

    @property
    def console_path(self) -> Path:
        assert self.workdir is not None
        return self.workdir / "console.log"

    def console(self) -> str:
        try:
            return self.console_path.read_text(errors="replace")
        except OSError:
            return ""

    def start(self) -> Px4Sitl:
        launcher = Path(self.sitl_dir) / "run-sih"
        if not launcher.is_file():
            raise Px4SitlError(f"{ENV_DIR} = {str(self.sitl_dir)!r}: no run-sih launcher there")
        if self.instance is None:
            pref = os.environ.get("PX4_SITL_INSTANCE")
            order = [int(pref)] if pref else list(INSTANCES)
            free = [n for n in order if instance_free(n)]
            if not free:
                raise Px4SitlError(f"no free PX4 SITL instance among {order}: ports or locks "
                                   "in use")
            self.instance = free[0]
        elif not instance_free(self.instance):
            raise Px4SitlError(f"PX4 SITL instance {self.instance}: ports or lock in use")
        self._cleanup_files()
        if self.workdir is None:
            self.workdir = Path(tempfile.mkdtemp(prefix=f"px4sitl{self.instance}-"))
            self._own_workdir = True
        env = dict(os.environ)
        env.update({"PX4_HOME_LAT": repr(self.home_lat_deg),
                    "PX4_HOME_LON": repr(self.home_lon_deg),
                    "PX4_HOME_ALT": repr(self.home_alt_m)})
        if self.speed_factor:
            env["PX4_SIM_SPEED_FACTOR"] = repr(float(self.speed_factor)).rstrip("0").rstrip(".")
        for k, v in self.params.items():
            env[f"PX4_PARAM_{k}"] = repr(v) if isinstance(v, float) else str(v)
        out = open(self.console_path, "wb")  # noqa: SIM115 - owned by the process
        self.proc = subprocess.Popen(
            ["/bin/sh", str(launcher), str(self.workdir), str(self.instance)],
            stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, env=env,
            start_new_session=True)
        out.close()
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                tail = self.console()[-2000:]
                self.stop()
                raise Px4SitlError(f"PX4 SITL exited with {self.proc.returncode} at start:\n{tail}")
            if "Startup script returned successfully" in self.console():
                log.info("PX4 SITL instance %d up (workdir %s)", self.instance, self.workdir)
                return self
            time.sleep(0.1)
        tail = self.console()[-2000:]
        self.stop()
        raise Px4SitlError(f"PX4 SITL did not start in {self.start_timeout_s:g} s:\n{tail}")

    def stop(self, timeout_s: float = 10.0) -> None:
        """SIGTERM the process group, SIGKILL after ``timeout_s``; remove lock/socket files."""
        p = self.proc
        if p is not None and p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(5.0)
        self._cleanup_files()
        if self._own_workdir and self.workdir is not None and not os.environ.get("PX4_SITL_KEEP"):
            shutil.rmtree(self.workdir, ignore_errors=True)

    def _cleanup_files(self) -> None:
        tmp = Path(tempfile.gettempdir())
        for name in (f"px4_lock-{self.instance}", f"px4-sock-{self.instance}"):
            with contextlib.suppress(OSError):
                (tmp / name).unlink()

    def __enter__(self) -> Px4Sitl:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
