// Explicit instantiations of the portable core for float (the MCU) and double (the host), so
// that the library target compiles every template once and the cross-compile check sees it all.

#include "qdd/core.hpp"

namespace qdd {

template class Transmission<float>;
template class Transmission<double>;
template class Finger2R<float>;
template class Finger2R<double>;
template class HandFrame<float>;
template class HandFrame<double>;
template class EncoderTracker<float>;
template class EncoderTracker<double>;
template class VelocityEstimator<float>;
template class VelocityEstimator<double>;
template class FingerController<float>;
template class FingerController<double>;

}  // namespace qdd
