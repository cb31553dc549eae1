// Explicit instantiations of the trajectory player, so the strict and cross-compiled builds see it.
#include "qdd/trajectory.hpp"

namespace qdd {

template class TrajectoryPlayer<float>;
template class TrajectoryPlayer<double>;

}  // namespace qdd
