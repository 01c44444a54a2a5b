"""prenav: vision-aided relative navigation by predictive rendering.

The navigator, the renderer and the scenario runner of the C++ library, with NumPy arrays for
frames, poses and covariances (the extension prenav._prenav; types in _prenav.pyi). Presets,
shaders and the shipped tanker models are found beside the extension (share/prenav/ in the
installed package) or, in a build tree, in the source tree.
"""
try:
    from ._prenav import (
        Dataset,
        Navigator,
        Renderer,
        TruthRig,
        __version__,
        pybind11_version,
        record_dataset,
        run_scenario,
    )
except ImportError as e:
    # The extension refuses a NumPy it cannot work with (built with pybind11 < 2.12, NumPy >= 2
    # running); pybind11 reports that as the cause of "initialization failed": say it last.
    if isinstance(e.__cause__, ImportError) and str(e.__cause__).startswith("prenav:"):
        raise e.__cause__ from None
    raise

__all__ = [
    "Dataset",
    "Navigator",
    "Renderer",
    "TruthRig",
    "__version__",
    "pybind11_version",
    "record_dataset",
    "run_scenario",
]
