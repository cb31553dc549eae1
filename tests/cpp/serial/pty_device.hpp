#pragma once
// A finger firmware app at the master end of a pseudo-terminal, run by its own thread in real
// time (1 ms steps of five 200 us FOC ticks): the device the serial client's tests
// (test_firmware_link.cpp) and the LinkPort test (tests/cpp/port) talk to over the slave end.
#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

#include "finger_app.hpp"

namespace qdd::serial_testing {

// A motionless finger whose serial port is a pty master, run by its own thread in real time.
class PtyDevice : public qdd::firmware::Hal {
 public:
  PtyDevice() {
    master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    grantpt(master_);
    unlockpt(master_);
    char name[128];
    ptsname_r(master_, name, sizeof(name));
    path_ = name;
    hold_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK);
    termios t{};
    tcgetattr(hold_, &t);
    cfmakeraw(&t);
    tcsetattr(hold_, TCSANOW, &t);
    app_.init(this, qdd::HandConfig<float>{}, 0);
    const std::uint32_t raw[2] = {100, 200};
    app_.set_encoder_reference(raw, qdd::Vec2<float>(2.57f * 1.8f, 2.57f * -0.2f));
    thread_ = std::thread([this] { run(); });
  }
  ~PtyDevice() { vanish(); }
  //! Stops the device and closes the pty (to the client: the device vanished).
  void vanish() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (master_ >= 0) ::close(master_);
    if (hold_ >= 0) ::close(hold_);
    master_ = hold_ = -1;
  }
  const std::string& path() const { return path_; }
  qdd::firmware::AppCounters counters() {
    std::lock_guard<std::mutex> lock(mutex_);
    return app_.counters();
  }
  qdd::ControlMode mode() {
    std::lock_guard<std::mutex> lock(mutex_);
    return app_.controller().state().mode;
  }
  //! f(const FingerApp&) under the device's lock: a look at the app between its ticks.
  template <class F>
  auto with_app(F f) {
    std::lock_guard<std::mutex> lock(mutex_);
    return f(static_cast<const qdd::firmware::FingerApp&>(app_));
  }

  std::uint32_t micros() override { return now_us_; }
  void read_sensors(qdd::FingerSensors<float>* s) override {
    s->encoder_raw[0] = 100;
    s->encoder_raw[1] = 200;
  }
  void write_duties(const qdd::FingerDuties<float>&) override {}
  std::size_t serial_read(std::uint8_t* buf, std::size_t cap) override {
    const ssize_t n = ::read(master_, buf, cap);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
  }
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override {
    const ssize_t k = ::write(master_, buf, n);
    return k > 0 ? static_cast<std::size_t>(k) : 0;
  }

 private:
  void run() {
    auto next = std::chrono::steady_clock::now();
    while (!stop_) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (int i = 0; i < 5; ++i) {
          now_us_ += 200;
          app_.foc_tick();
          app_.poll();
        }
      }
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
    }
  }
  qdd::firmware::FingerApp app_;
  std::mutex mutex_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::uint32_t now_us_ = 0;
  int master_ = -1, hold_ = -1;
  std::string path_;
};

}  // namespace qdd::serial_testing
