#pragma once
// prenav.TruthRig: the truth pipeline's frames and IMU errors for states flown outside the
// simulator (truth_rig.cpp).
#include <pybind11/pybind11.h>

void bind_truth_rig(pybind11::module_& m);
