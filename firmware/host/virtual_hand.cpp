// The virtual hand: firmware app + simulated plant + paced pseudo-terminal link (see header).
#include "virtual_hand.hpp"

#include <cstdio>

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

namespace qdd::virtual_hand {

namespace {

double wall_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

void sleep_until_wall(double t) {
  const double dt = t - wall_seconds();
  if (dt <= 0) return;
  timespec ts;
  ts.tv_sec = static_cast<time_t>(dt);
  ts.tv_nsec = static_cast<long>((dt - static_cast<double>(ts.tv_sec)) * 1e9);
  nanosleep(&ts, nullptr);
}

struct TimedByte {
  double due;  // simulated time at which the byte has fully arrived (s)
  std::uint8_t byte;
};

}  // namespace

class VirtualFinger final : public firmware::Hal {
 public:
  VirtualFinger(const HandConfig<double>& config, int side, const VirtualOptions& options)
      : config_(config),
        options_(options),
        side_(side),
        plant_(options.has_truth ? options.truth.plant : config,
               side == 0 ? Side::kLeft : Side::kRight,
               options.seed * 2 + static_cast<std::uint64_t>(side), options.plant,
               options.has_truth ? options.truth.motor[side] : nullptr),
        rng_(options.seed * 7919 + static_cast<std::uint64_t>(side)) {}

  ~VirtualFinger() { stop(); }

  bool start(std::string* error) {
    stop();
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
      *error = std::string("cannot create a pseudo-terminal: ") + std::strerror(errno);
      close_fds();
      return false;
    }
    char name[128];
    if (::ptsname_r(master_, name, sizeof(name)) != 0) {
      *error = std::string("ptsname: ") + std::strerror(errno);
      close_fds();
      return false;
    }
    // Keep the slave open ourselves: the master then never reads EIO between clients.
    hold_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (hold_ < 0) {
      *error = std::string("cannot open ") + name + ": " + std::strerror(errno);
      close_fds();
      return false;
    }
    termios tio{};
    ::tcgetattr(hold_, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(hold_, TCSANOW, &tio);
    port_ = name;
    const Status s = app_.init(this, convert_config<float>(config_), static_cast<std::uint8_t>(side_));
    if (s != Status::kOk) {
      *error = std::string("firmware rejected the hand description: ") + status_name(s);
      close_fds();
      return false;
    }
    const FingerSensors<double> sensors = plant_.sense();
    const Vec2<double> q = plant_.q();
    app_.set_encoder_reference(sensors.encoder_raw,
                               Vec2<float>(static_cast<float>(q[0]), static_cast<float>(q[1])));
    time_ = plant_.time();
    stop_.store(false);
    running_.store(true);
    thread_ = std::thread(&VirtualFinger::loop, this);
    return true;
  }

  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    running_.store(false);
    close_fds();
  }

  std::string port() const { return port_; }
  bool running() const { return running_.load(); }

  VirtualStats stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

  void set_external_force(const Vec2<double>& f) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_force_ = f;
    force_changed_ = true;
  }

  // ---- firmware::Hal ----
  bool store_calibration(const std::uint8_t* data, std::size_t n) override {
    if (options_.calibration_file.empty()) return false;
    const std::string path = store_path();
    std::FILE* f = std::fopen((path + ".tmp").c_str(), "wb");
    if (f == nullptr) return false;
    const bool ok = std::fwrite(data, 1, n, f) == n;
    if (std::fclose(f) != 0 || !ok) return false;
    return std::rename((path + ".tmp").c_str(), path.c_str()) == 0;  // never a half record
  }
  std::size_t load_calibration(std::uint8_t* buf, std::size_t cap) override {
    if (options_.calibration_file.empty()) return 0;
    std::FILE* f = std::fopen(store_path().c_str(), "rb");
    if (f == nullptr) return 0;
    const std::size_t n = std::fread(buf, 1, cap, f);
    std::fclose(f);
    return n;
  }
  std::uint32_t micros() override {
    return static_cast<std::uint32_t>(static_cast<std::uint64_t>(time_ * 1e6 + 0.5));
  }
  void read_sensors(FingerSensors<float>* s) override {
    const FingerSensors<double> d = plant_.sense();
    for (int m = 0; m < 2; ++m) {
      s->encoder_raw[m] = d.encoder_raw[m];
      s->currents[m].a = static_cast<float>(d.currents[m].a);
      s->currents[m].b = static_cast<float>(d.currents[m].b);
      s->currents[m].c = static_cast<float>(d.currents[m].c);
    }
  }
  void write_duties(const FingerDuties<float>& f) override {
    for (int m = 0; m < 2; ++m) {
      duties_.motor[m].a = f.motor[m].a;
      duties_.motor[m].b = f.motor[m].b;
      duties_.motor[m].c = f.motor[m].c;
    }
  }
  std::size_t serial_read(std::uint8_t* buf, std::size_t cap) override {
    std::size_t n = 0;
    while (n < cap && !rx_.empty() && rx_.front().due <= time_) {
      buf[n++] = rx_.front().byte;
      rx_.pop_front();
    }
    return n;
  }
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override {
    std::size_t k = 0;
    while (k < n && uart_.size() < options_.uart_buffer) uart_.push_back(buf[k++]);
    return k;
  }

 private:
  void close_fds() {
    if (master_ >= 0) ::close(master_);
    if (hold_ >= 0) ::close(hold_);
    master_ = hold_ = -1;
  }

  // One byte through the impairments; false if it is lost.
  bool impair(std::uint8_t* b) {
    if (options_.drop_rate > 0 && uniform_(rng_) < options_.drop_rate) {
      ++live_.bytes_dropped;
      return false;
    }
    if (options_.corrupt_rate > 0 && uniform_(rng_) < options_.corrupt_rate) {
      *b = static_cast<std::uint8_t>(*b ^ (1u << (rng_() % 8)));
      ++live_.bytes_corrupted;
    }
    return true;
  }

  void pump_from_host() {
    std::uint8_t buf[512];
    for (;;) {
      const ssize_t n = ::read(master_, buf, sizeof(buf));
      if (n <= 0) break;
      live_.bytes_from_host += static_cast<std::uint64_t>(n);
      // The bytes arrived at the wall clock's now, which is ahead of the device's time while
      // the loop catches up after a late period: stamp them there, so that a catch-up (device
      // time running faster than the wall clock) cannot deliver them early. A lag beyond the
      // catch-up window (kMaxLag) is a stall the loop skips, not time the device lives through.
      const double lag = sim0_ + (wall_seconds() - wall0_) * rtf_ - time_;
      const double arrived = time_ + (lag < 0 ? 0 : lag > kMaxLag ? kMaxLag : lag);
      for (ssize_t i = 0; i < n; ++i) {
        rx_free_ = (rx_free_ > arrived ? rx_free_ : arrived) + byte_time_;
        std::uint8_t b = buf[i];
        if (impair(&b)) rx_.push_back({rx_free_ + options_.latency, b});
      }
    }
  }

  void pump_to_host(double dt) {
    tx_credit_ += dt / byte_time_;
    while (tx_credit_ >= 1.0 && !uart_.empty()) {
      std::uint8_t b = uart_.front();
      uart_.pop_front();
      tx_credit_ -= 1.0;
      tx_clock_ = (tx_clock_ > time_ - dt ? tx_clock_ : time_ - dt) + byte_time_;
      if (impair(&b)) wire_.push_back({tx_clock_ + options_.latency, b});
    }
    if (uart_.empty() && tx_credit_ > 1.0) tx_credit_ = 1.0;  // an idle line banks no time
    std::uint8_t out[512];
    std::size_t n = 0;
    while (!wire_.empty() && wire_.front().due <= time_ && n < sizeof(out)) {
      out[n++] = wire_.front().byte;
      wire_.pop_front();
    }
    if (n == 0) return;
    const ssize_t w = ::write(master_, out, n);
    const std::size_t written = w > 0 ? static_cast<std::size_t>(w) : 0;
    live_.bytes_to_host += written;
    live_.bytes_dropped += n - written;  // nobody reads the pty: the line drops bytes
  }

  void loop() {
    byte_time_ = 10.0 / options_.baud;
    rtf_ = options_.realtime_factor > 0 ? options_.realtime_factor : 1.0;
#ifdef __linux__
    // The default 50 us timer slack would make every 200 us period end late by about that.
    prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);  // 1 us; best effort
#endif
    wall0_ = wall_seconds();
    sim0_ = time_;
    std::uint32_t tick = 0;
    while (!stop_.load()) {
      // Re-read before every tick: a SetParam of control.impedance_rate (or foc_ratio)
      // changes the firmware's periods at once, and the plant must advance by the period the
      // firmware believes in, or its velocity estimate and telemetry clock run off the truth.
      const double foc_dt = static_cast<double>(app_.foc_period());
      const std::uint32_t ratio = app_.foc_ratio();
      pump_from_host();
      app_.foc_tick();
      plant_.apply(duties_);
      plant_.set_foc_period(foc_dt);
      plant_.advance(foc_dt);
      time_ += foc_dt;
      // Pace each FOC period against the wall clock (never trying to catch up a long stall)
      // before anything leaves: no byte reaches the host before its wall-clock time.
      const double target = wall0_ + (time_ - sim0_) / rtf_;
      const double now = wall_seconds();
      if (now > target + kMaxLag) {
        ++live_.late_periods;
        wall0_ = now;
        sim0_ = time_;
      } else {
        sleep_until_wall(target);
      }
      // Serve what arrived during this period at its end (as the MCU's main loop would),
      // so that replies leave in the same period.
      app_.poll();
      pump_to_host(foc_dt);
      if (++tick % (ratio > 0 ? ratio : 1) == 0) publish();
    }
  }

  void publish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (force_changed_) {
      plant_.set_external_force(pending_force_);
      force_changed_ = false;
    }
    stats_ = live_;
    stats_.app = app_.counters();
    stats_.time = time_;
    stats_.firmware_faults = app_.firmware_faults();
    stats_.controller_faults = app_.controller().state().faults;
    stats_.mode = static_cast<int>(app_.controller().state().mode);
    stats_.theta[0] = plant_.theta()[0];
    stats_.theta[1] = plant_.theta()[1];
    stats_.calibration = app_.calibration();
  }

  HandConfig<double> config_;
  VirtualOptions options_;
  int side_;
  sim::FingerPlant plant_;
  firmware::FingerApp app_{};
  FingerDuties<double> duties_{};
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::deque<TimedByte> rx_;
  std::deque<std::uint8_t> uart_;
  std::deque<TimedByte> wire_;
  double rx_free_ = 0, tx_clock_ = 0, tx_credit_ = 0, byte_time_ = 10.0 / 921600.0;
  double time_ = 0;
  // Pacing: device time sim0_ was due at wall time wall0_; device time runs rtf_ x the wall's.
  // Behind the wall clock by more than kMaxLag (s), the loop stops catching up and re-anchors.
  static constexpr double kMaxLag = 0.02;
  double wall0_ = 0, sim0_ = 0, rtf_ = 1;
  int master_ = -1, hold_ = -1;
  std::string store_path() const {
    return options_.calibration_file + (side_ == 0 ? ".left" : ".right");
  }

  std::string port_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  mutable std::mutex mutex_;
  VirtualStats stats_{};  // snapshot for other threads (under mutex_)
  VirtualStats live_{};   // the finger thread's own counters
  Vec2<double> pending_force_{0, 0};
  bool force_changed_ = false;
};

VirtualHand::VirtualHand(const HandConfig<double>& config, const VirtualOptions& options) {
  for (int s = 0; s < 2; ++s) fingers_[s] = std::make_unique<VirtualFinger>(config, s, options);
}

VirtualHand::~VirtualHand() { stop(); }

bool VirtualHand::start(std::string* error) {
  for (auto& f : fingers_)
    if (!f->start(error)) {
      stop();
      return false;
    }
  return true;
}

void VirtualHand::stop() {
  for (auto& f : fingers_)
    if (f) f->stop();
}

std::string VirtualHand::port(int side) const { return fingers_[side & 1]->port(); }
VirtualStats VirtualHand::stats(int side) const { return fingers_[side & 1]->stats(); }
bool VirtualHand::running() const { return fingers_[0]->running() && fingers_[1]->running(); }
void VirtualHand::set_external_force(int side, const Vec2<double>& force) {
  fingers_[side & 1]->set_external_force(force);
}

}  // namespace qdd::virtual_hand
