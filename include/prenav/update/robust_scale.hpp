#pragma once
// The robust scale of the direct image update's residuals (DirectConfig: the Huber weights'
// scale and the residual's sigma in its R).
#include <vector>

namespace prenav::update {

/// 1.4826 times the median of `abs_values` (absolute residuals): the standard deviation of
/// the Gaussian part of a contaminated sample. For x ~ N(0, sigma^2) the median of |x| is
/// Phi^-1(0.75) sigma = 0.6745 sigma, and 1 / 0.6745 = 1.4826. The upper median for an even
/// count; 0 for none. Reorders abs_values (nth_element: no copy, no allocation).
double robust_sigma(std::vector<double>& abs_values);

}  // namespace prenav::update
