// Explicit instantiations of the core's function templates and small structs, for float (the
// MCU) and double (the host). core.cpp instantiates the classes; this file covers the free
// functions and checks that FingerController does not use itself (clarke's inverse, phase
// voltages, field lookup, config conversion, ...), so that the strict build (-fno-exceptions
// -fno-rtti -Werror) and the Cortex-M4F cross-compile (-Wdouble-promotion) see every line of
// every core header, not only the parts the controller happens to call.

#include "qdd/core.hpp"

namespace qdd {

#define QDD_INSTANTIATE_CORE_FUNCTIONS(T)                                                      \
  template struct JointLimits<T>;                                                              \
  template struct JointImpedanceCommand<T>;                                                    \
  template struct CartesianImpedanceCommand<T>;                                                \
  template struct SpecialCase<T>;                                                              \
  template struct PiConfig<T>;                                                                 \
  template struct FocConfig<T>;                                                                \
  template bool is_finite<T>(T);                                                               \
  template bool is_finite<T>(const Vec2<T>&);                                                  \
  template Status check_non_negative<T>(T);                                                    \
  template Status check_non_negative<T>(const Vec2<T>&);                                       \
  template Status check_positive<T>(T);                                                        \
  template T clamp_symmetric<T>(T, T);                                                         \
  template T wrap_two_pi<T>(T);                                                                \
  template AlphaBeta<T> clarke<T>(const PhaseValues<T>&);                                      \
  template PhaseValues<T> inverse_clarke<T>(const AlphaBeta<T>&);                              \
  template DirectQuadrature<T> park<T>(const AlphaBeta<T>&, T);                                \
  template AlphaBeta<T> inverse_park<T>(const DirectQuadrature<T>&, T);                        \
  template T svpwm_linear_limit<T>(T);                                                         \
  template Status svpwm<T>(const AlphaBeta<T>&, T, PhaseValues<T>*);                           \
  template PhaseValues<T> phase_voltages<T>(const PhaseValues<T>&, T);                         \
  template T pi_step<T>(const PiConfig<T>&, PiState<T>&, T, T, T);                             \
  template Status foc_step<T>(const FocConfig<T>&, FocState<T>&, const PhaseValues<T>&, T, T,  \
                              T, PhaseValues<T>*);                                             \
  template Vec2<T> joint_impedance_torque<T>(const JointImpedanceCommand<T>&, const Vec2<T>&,  \
                                             const Vec2<T>&);                                  \
  template CartesianOutput<T> cartesian_impedance_torque<T>(                                   \
      const Finger2R<T>&, const CartesianImpedanceCommand<T>&, const SpecialCase<T>&,          \
      const Vec2<T>&, const Vec2<T>&);                                                         \
  template const ConfigField<T>* config_fields<T>(std::size_t*);                               \
  template const ConfigField<T>* find_config_field<T>(const char*);                            \
  template Status check_field_value<T>(FieldRule, T);                                          \
  template Status validate<T>(const HandConfig<T>&, const char**, const ConfigRelation<T>**);  \
  template T torque_constant<T>(const HandConfig<T>&);

QDD_INSTANTIATE_CORE_FUNCTIONS(float)
QDD_INSTANTIATE_CORE_FUNCTIONS(double)

#undef QDD_INSTANTIATE_CORE_FUNCTIONS

template HandConfig<float> convert_config<float, double>(const HandConfig<double>&);
template HandConfig<double> convert_config<double, float>(const HandConfig<float>&);

}  // namespace qdd
