"""Types of the extension prenav._prenav (src/python/prenav_python.cpp).

Arrays are float64 unless said otherwise; frames are 2-D uint8 arrays (rows, columns).
"""
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: The pybind11 the extension was compiled with (NumPy 2 needs >= 2.12).
pybind11_version: str

_Vector3 = Union[npt.NDArray[np.float64], Sequence[float]]
_Matrix3 = Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]
#: ("imu", t_s, dt_s, dtheta_ib_b, dv_ib_b) or ("frame", t_s, path)
_Event = Tuple[Any, ...]

class Dataset:
    """A recorded dataset (ASL/EuRoC layout)."""

    def __init__(self, dir: str) -> None: ...
    @property
    def initial_state(self) -> Dict[str, Any]:
        """t_s, wing_C_b_e, wing_v_eb_e_m_per_s, wing_p_eb_e_m, wing_accel_bias_m_per_s2,
        wing_gyro_bias_rad_per_s, lead_p_L_e_m, lead_v_L_L_m_per_s, lead_rpy_rad and, when
        recorded, covariance (24x24)."""
    def events(self) -> List[_Event]:
        """IMU samples ('imu', t_s, dt_s, dtheta, dv) and frames ('frame', t_s, path) in time
        order."""
    def read_frame(self, path: str) -> npt.NDArray[np.uint8]:
        """An image file as a 2-D uint8 array; FileNotFoundError / ValueError naming it."""

class Navigator:
    """The relative navigator (nav/navigator.hpp)."""

    def __init__(self, config_path: str, initial_state: Dict[str, Any]) -> None:
        """ValueError for a state or covariance the navigator refuses; TypeError naming the
        initial_state key of a value of the wrong type."""
    def feed_imu(
        self, t_s: float, dt_s: float, dtheta_ib_b: _Vector3, dv_ib_b: _Vector3
    ) -> str:
        """The sample's status: 'ok', 'gap' (accepted) or the reason it was refused."""
    def feed_frame(self, t_s: float, frame: npt.NDArray[np.uint8]) -> str:
        """The frame's outcome ('ok', ...). The frame must be a 2-D uint8 array of the
        camera's size: TypeError for another dtype (nothing is converted), ValueError for
        another shape."""
    def feed(self, event: _Event, dataset: Dataset) -> str:
        """One event of Dataset.events()."""
    def flush(self) -> None: ...
    def solution(self, covariance_now: bool = False) -> Dict[str, Any]:
        """t_s, covariance_t_s, p_LW_W_m, C_L_W, cov_W (6x6), p_LW_n_m, C_L_n, cov_n, s_c_m,
        C_L_c, cov_c, v_L_L_m_per_s, v_LW_W_m_per_s, health (a dict) and integrity (a dict:
        pl_W_m, pl_radial_m, pl_attitude_deg, phase, alert_limit_m, alert)."""
    def set_phase(self, phase: str) -> None:
        """'precontact' or 'contact': the alert limit of the integrity alert."""
    @staticmethod
    def for_scenario(
        scenario_path: str, initial_state: Dict[str, Any], mode: str = "thread"
    ) -> "Navigator":
        """The navigator of a scenario (its filter, camera and image update) in mode
        'thread' or 'synchronous' (ValueError otherwise)."""

class Renderer:
    """The batch renderer of a model (render/batch_renderer.hpp)."""

    def __init__(
        self,
        model_path: str,
        camera: Dict[str, Any],
        downscale: int = 1,
        max_tiles: int = 64,
    ) -> None:
        """camera: fx_px, fy_px, cx_px, cy_px (numbers), width_px, height_px (integers),
        optionally distortion_model (str) and distortion_coefficients (4 numbers), checked as
        a renderer config file's: ValueError / TypeError naming the key."""
    def render(self, poses: Sequence[Tuple[_Vector3, _Matrix3]]) -> npt.NDArray[np.uint8]:
        """The atlas of (s_c, C_L_c) poses (a copy): tile k in rows [k h, (k + 1) h)."""

class TruthRig:
    """The truth pipeline's frames and IMU errors of a scenario (sim/truth_frames.hpp,
    ins/imu_simulator.hpp) for states flown outside the simulator (scripts/closed_loop/)."""

    def __init__(self, scenario_path: str) -> None:
        """ValueError unless the scenario's sensor is an image with a truth block."""
    def start_run(self, seed: int, t0_s: float = 0.0) -> Dict[str, Any]:
        """Draw a run's effects from seed: returns the true camera (C_W_c_true,
        p_c_W_true_m, time_offset_s)."""
    def frame(
        self,
        t_s: float,
        wing_C_b_e: _Matrix3,
        wing_p_eb_e_m: _Vector3,
        wing_v_eb_e_m_per_s: _Vector3,
        lead_C_L_e: _Matrix3,
        lead_p_L_e_m: _Vector3,
        lead_v_L_e_m_per_s: _Vector3,
    ) -> npt.NDArray[np.uint8]:
        """The true camera's frame of the tanker (reference point, attitude, velocity in
        ECEF) from the receiver (IMU origin); RuntimeError before start_run()."""
    def corrupt_imu(
        self, t_s: float, dt_s: float, dtheta_ib_b: _Vector3, dv_ib_b: _Vector3
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The measured increments of an ideal sample (the scenario's IMU error model)."""
    def triangles_L(self, exclude: Sequence[str] = ...) -> npt.NDArray[np.float64]:
        """The truth airframe's triangles in L (N, 3, 3), without the parts whose name or
        material contains one of exclude."""
    @property
    def info(self) -> Dict[str, Any]:
        """name, imu_interval_s, initial_covariance (24x24), p_c_W_m, C_W_c, nozzle_L_m,
        receptacle_W_m, precontact_receptacle_L_m, contact_receptacle_L_m."""

def run_scenario(
    path: str,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    threads: int = 1,
) -> Dict[str, Any]:
    """The ensemble summary of a scenario (summary.json as a dict). Ctrl-C (SIGINT) stops
    it within a fraction of a second: KeyboardInterrupt."""

def record_dataset(path: str, out_dir: str, run: int = 0) -> Dict[str, Any]:
    """Record one run of a scenario as a dataset; returns its estimates (t_s, est_p_W_m,
    status)."""
