// A bare-metal main for the cross-compile check: runs FingerController<float> on synthetic
// sensor data (a slow sweep of both encoders and small phase currents) and writes the duties
// to a volatile sink, so the linker keeps the whole control stack and its size is real.
// It is never flashed: the ESP32 firmware has its own entry point (firmware/esp32/).

#include <cstdint>

#include "qdd/controller.hpp"

namespace {

volatile float g_duty_sink = 0.0f;           // what a PWM peripheral would receive
volatile std::uint32_t g_status_sink = 0;    // faults and mode, as telemetry would read them
volatile std::uint32_t g_encoder_source = 0;  // stands in for an SPI read of the encoders

}  // namespace

// At namespace scope (as firmware keeps it), so check.sh can report its RAM from the symbol.
qdd::FingerController<float> g_finger_controller;

int main() {
  using namespace qdd;
  HandConfig<float> config;
  FingerController<float>& controller = g_finger_controller;
  const char* bad_field = nullptr;
  if (controller.configure(config, &bad_field) != Status::kOk) return 1;

  const std::uint32_t home[2] = {1000u, 3000u};
  const Transmission<float>& tr = controller.transmission();
  controller.set_encoder_reference(home, tr.motor_angles(Vec2<float>(1.0f, 0.5f)));

  CartesianImpedanceCommand<float> cmd;
  cmd.x_d = Vec2<float>(0.02f, 0.07f);
  cmd.stiffness = Vec2<float>(100.0f, 100.0f);
  cmd.damping = Vec2<float>(1.0f, 1.0f);
  cmd.force_limit = Vec2<float>(2.0f, 2.0f);
  if (controller.set_cartesian_impedance(cmd) != Status::kOk) return 2;

  StiffnessTrigger<float> trigger;
  trigger.then = cmd;
  controller.arm_trigger(trigger);

  FingerSensors<float> sensors;
  FingerDuties<float> duties;
  for (std::uint32_t tick = 0; tick < 50000u; ++tick) {
    const std::uint32_t sweep = g_encoder_source + tick / 8u;
    sensors.encoder_raw[0] = (home[0] + sweep) % 16384u;
    sensors.encoder_raw[1] = (home[1] + 16384u - sweep % 16384u) % 16384u;
    const float i = 0.001f * static_cast<float>(tick % 100u);
    for (int m = 0; m < 2; ++m) sensors.currents[m] = {i, -0.5f * i, -0.5f * i};
    controller.tick(sensors, &duties);
    for (int m = 0; m < 2; ++m)
      g_duty_sink = duties.motor[m].a + duties.motor[m].b + duties.motor[m].c;
    if (tick == 25000u) controller.clear_faults();
  }
  g_status_sink = controller.state().faults | (static_cast<std::uint32_t>(controller.state().mode) << 8);
  return 0;
}
