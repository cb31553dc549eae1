// Serial client of one finger: termios, reader thread, request/reply, heartbeat, recording.
#include "serial/finger_link.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace qdd::serial {

namespace p = qdd::protocol;

double now_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

const char* link_status_name(LinkStatus s) {
  switch (s) {
    case LinkStatus::kOk: return "ok";
    case LinkStatus::kOpenFailed: return "open_failed";
    case LinkStatus::kDisconnected: return "disconnected";
    case LinkStatus::kTimeout: return "timeout";
    case LinkStatus::kVersionMismatch: return "version_mismatch";
    case LinkStatus::kRefused: return "refused";
    case LinkStatus::kBadReply: return "bad_reply";
  }
  return "unknown";
}

namespace {

speed_t speed_of(double baud) {
  struct Entry {
    double baud;
    speed_t code;
  };
  static const Entry kTable[] = {{9600, B9600},       {19200, B19200},     {38400, B38400},
                                 {57600, B57600},     {115200, B115200},   {230400, B230400},
                                 {460800, B460800},   {500000, B500000},   {921600, B921600},
                                 {1000000, B1000000}, {2000000, B2000000}};
  for (const Entry& e : kTable)
    if (e.baud == baud) return e.code;
  return B921600;
}

}  // namespace

LinkStatus FingerLink::open(const std::string& port, const LinkOptions& options,
                            std::string* error) {
  close();
  options_ = options;
  fd_ = ::open(port.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    *error = "cannot open serial port " + port + ": " + std::strerror(errno);
    return LinkStatus::kOpenFailed;
  }
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) {
    *error = port + " is not a serial port: " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return LinkStatus::kOpenFailed;
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed_of(options.baud));
  ::cfsetospeed(&tio, speed_of(options.baud));
  ::tcsetattr(fd_, TCSANOW, &tio);
  ::tcflush(fd_, TCIOFLUSH);  // stale telemetry from an earlier session
  if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
    *error = std::string("pipe: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return LinkStatus::kOpenFailed;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    replies_.clear();
    waiting_.clear();
    have_latest_ = false;
    recording_ = false;
    record_.clear();
    stats_ = LinkStats{};
    time_wraps_ = 0;
    last_time_us_ = 0;
  }
  stop_.store(false);
  disconnected_.store(false);
  heartbeat_on_.store(options.heartbeat > 0);
  last_tx_.store(now_seconds());
  // A lone delimiter ends whatever partial frame the device might hold.
  const std::uint8_t zero = 0;
  if (::write(fd_, &zero, 1) < 0 && errno != EAGAIN) {
    *error = "cannot write to " + port + ": " + std::strerror(errno);
    close();
    return LinkStatus::kOpenFailed;
  }
  reader_ = std::thread(&FingerLink::reader_loop, this);

  p::Hello hello;
  hello.session_id = options.session_id != 0
                         ? options.session_id
                         : static_cast<std::uint32_t>(now_seconds() * 1e6) | 1u;
  p::Frame reply;
  Status device_status = Status::kOk;
  // The handshake and the rate request are idempotent: re-sent when a noisy line eats them.
  LinkStatus s = LinkStatus::kTimeout;
  for (int attempt = 0; attempt < 3 && s == LinkStatus::kTimeout; ++attempt)
    s = request_msg(p::MsgType::kHello, hello, &reply, &device_status, error);
  if (s == LinkStatus::kRefused && device_status == Status::kVersionMismatch) {
    *error = port + ": the device does not speak protocol version " +
             std::to_string(p::kProtocolVersion);
    close();
    return LinkStatus::kVersionMismatch;
  }
  if (s != LinkStatus::kOk) {
    *error = port + ": handshake failed (" + *error + ")";
    close();
    return s;
  }
  if (reply.type != p::MsgType::kHelloReply || !p::unpack(reply, &device_)) {
    *error = port + ": handshake answered with a malformed reply";
    close();
    return LinkStatus::kBadReply;
  }
  if (device_.protocol_version != p::kProtocolVersion) {
    *error = port + ": device protocol version " + std::to_string(device_.protocol_version) +
             ", this client speaks " + std::to_string(p::kProtocolVersion);
    close();
    return LinkStatus::kVersionMismatch;
  }
  if (device_.session_id != hello.session_id) {
    *error = port + ": handshake echoed another session id";
    close();
    return LinkStatus::kBadReply;
  }
  p::SetTelemetryMsg tel;
  tel.rate_hz = static_cast<float>(options.telemetry_rate);
  s = LinkStatus::kTimeout;
  for (int attempt = 0; attempt < 3 && s == LinkStatus::kTimeout; ++attempt)
    s = request_msg(p::MsgType::kSetTelemetry, tel, nullptr, &device_status, error);
  if (s != LinkStatus::kOk) {
    *error = port + ": telemetry rate refused (" + *error + ")";
    close();
    return s;
  }
  return LinkStatus::kOk;
}

void FingerLink::close() {
  if (fd_ < 0) return;
  if (!disconnected_.load()) {
    // Best effort: leave the finger limp and quiet (no waiting: the device may be gone).
    p::Frame f;
    f.type = p::MsgType::kSetIdle;
    f.seq = seq_++;
    f.length = 0;
    write_frame(f);
    p::SetTelemetryMsg tel;
    p::pack(p::MsgType::kSetTelemetry, seq_++, tel, &f);
    write_frame(f);
  }
  stop_.store(true);
  const std::uint8_t b = 1;
  if (wake_[1] >= 0) (void)!::write(wake_[1], &b, 1);
  if (reader_.joinable()) reader_.join();
  for (int& fd : wake_) {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
  ::close(fd_);
  fd_ = -1;
  disconnected_.store(true);
  cv_.notify_all();
}

void FingerLink::set_kinematics(const Transmission<double>& tr, const Finger2R<double>& finger) {
  std::lock_guard<std::mutex> lock(mutex_);
  transmission_ = tr;
  finger_ = finger;
}

bool FingerLink::write_frame(const p::Frame& f) {
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  if (p::encode_frame(f, wire, sizeof(wire), &n) != Status::kOk) return false;
  std::lock_guard<std::mutex> lock(write_mutex_);
  if (fd_ < 0) return false;
  std::size_t done = 0;
  const double deadline = now_seconds() + options_.timeout;
  while (done < n) {
    const ssize_t k = ::write(fd_, wire + done, n - done);
    if (k > 0) {
      done += static_cast<std::size_t>(k);
      continue;
    }
    if (k < 0 && errno != EAGAIN && errno != EINTR) {
      mark_disconnected();
      return false;
    }
    if (now_seconds() > deadline) return false;  // output stuck: give up, bounded
    pollfd pfd{fd_, POLLOUT, 0};
    ::poll(&pfd, 1, 5);
  }
  last_tx_.store(now_seconds());
  std::lock_guard<std::mutex> slock(mutex_);
  stats_.bytes_tx += n;
  return true;
}

bool FingerLink::write_raw(const std::uint8_t* data, std::size_t n) {
  std::lock_guard<std::mutex> lock(write_mutex_);
  if (fd_ < 0 || disconnected_.load()) return false;
  std::size_t done = 0;
  const double deadline = now_seconds() + options_.timeout;
  while (done < n && now_seconds() < deadline) {
    const ssize_t k = ::write(fd_, data + done, n - done);
    if (k > 0) {
      done += static_cast<std::size_t>(k);
    } else if (k < 0 && errno != EAGAIN && errno != EINTR) {
      mark_disconnected();
      return false;
    } else {
      pollfd pfd{fd_, POLLOUT, 0};
      ::poll(&pfd, 1, 5);
    }
  }
  return done == n;
}

void FingerLink::mark_disconnected() {
  disconnected_.store(true);
  cv_.notify_all();
}

LinkStatus FingerLink::request(p::MsgType type, const std::uint8_t* payload, std::size_t n,
                               p::Frame* reply, Status* device_status, std::string* error,
                               double timeout) {
  if (timeout < 0) timeout = options_.timeout;
  *device_status = Status::kOk;
  if (fd_ < 0 || disconnected_.load()) {
    *error = "the device is disconnected";
    return LinkStatus::kDisconnected;
  }
  p::Frame f;
  if (p::make_frame(type, 0, payload, n, &f) != Status::kOk) {  // never truncate a command
    *error = "payload of " + std::to_string(n) + " bytes exceeds the protocol maximum of " +
             std::to_string(p::kMaxPayload);
    *device_status = Status::kBufferTooSmall;
    return LinkStatus::kRefused;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    f.seq = seq_++;
    if (seq_ == 0) seq_ = 1;
    waiting_.push_back(f.seq);
    ++stats_.commands;
  }
  auto unregister = [&]() {
    for (auto it = waiting_.begin(); it != waiting_.end(); ++it)
      if (*it == f.seq) {
        waiting_.erase(it);
        break;
      }
  };
  if (!write_frame(f)) {
    std::lock_guard<std::mutex> lock(mutex_);
    unregister();
    *error = disconnected_.load() ? "the device is disconnected" : "write timed out";
    return disconnected_.load() ? LinkStatus::kDisconnected : LinkStatus::kTimeout;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  p::Frame got;
  bool found = false;
  while (!found) {
    for (auto it = replies_.begin(); it != replies_.end(); ++it)
      if (it->seq == f.seq) {
        got = *it;
        replies_.erase(it);
        found = true;
        break;
      }
    if (found) break;
    if (disconnected_.load()) {
      unregister();
      *error = "the device disconnected while waiting for an answer";
      return LinkStatus::kDisconnected;
    }
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) {
      // one last look
      for (auto it = replies_.begin(); it != replies_.end(); ++it)
        if (it->seq == f.seq) {
          got = *it;
          replies_.erase(it);
          found = true;
          break;
        }
      if (!found) {
        unregister();
        *error = "no answer within " + std::to_string(timeout) + " s";
        return LinkStatus::kTimeout;
      }
    }
  }
  unregister();
  lock.unlock();
  if (reply) *reply = got;
  if (got.type == p::MsgType::kAck || got.type == p::MsgType::kError) {
    p::AckMsg a;
    if (!p::unpack(got, &a)) {
      *error = "malformed acknowledgement";
      return LinkStatus::kBadReply;
    }
    *device_status = static_cast<Status>(a.status);
    if (a.status != 0 || got.type == p::MsgType::kError) {
      *error = std::string("device refused: ") + status_name(*device_status);
      return LinkStatus::kRefused;
    }
  }
  return LinkStatus::kOk;
}

void FingerLink::note_desired(std::uint8_t kind, const Vec2<double>& value) {
  std::lock_guard<std::mutex> lock(mutex_);
  desired_kind_ = kind;
  desired_ = value;
}

bool FingerLink::latest(TelemetrySample* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!have_latest_) return false;
  *out = latest_;
  return true;
}

LinkStatus FingerLink::wait_device_time(double device_time, double timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  while (!(have_latest_ && latest_.device_time >= device_time)) {
    if (disconnected_.load()) return LinkStatus::kDisconnected;
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout)
      return (have_latest_ && latest_.device_time >= device_time) ? LinkStatus::kOk
                                                                    : LinkStatus::kTimeout;
  }
  return LinkStatus::kOk;
}

LinkStatus FingerLink::wait_ack_seq(std::uint16_t seq, double timeout, TelemetrySample* out) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  // Sequence numbers wrap: "reached" means within half the range ahead.
  auto reached = [&]() {
    return have_latest_ &&
           static_cast<std::uint16_t>(latest_.t.ack_seq - seq) < 0x8000u;
  };
  while (!reached()) {
    if (disconnected_.load()) return LinkStatus::kDisconnected;
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && !reached())
      return LinkStatus::kTimeout;
  }
  if (out) *out = latest_;
  return LinkStatus::kOk;
}

void FingerLink::start_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  record_.clear();
  recording_ = true;
}

std::vector<TelemetrySample> FingerLink::stop_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  recording_ = false;
  std::vector<TelemetrySample> out;
  out.swap(record_);
  return out;
}

LinkStats FingerLink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void FingerLink::on_frame(const p::Frame& f) {
  if (f.type == p::MsgType::kTelemetry) {
    p::Telemetry t;
    if (!p::unpack(f, &t)) {
      ++stats_.bad_frames;
      return;
    }
    ++stats_.telemetry;
    if (have_latest_) {
      const std::uint16_t gap = static_cast<std::uint16_t>(f.seq - last_tel_seq_ - 1);
      if (gap < 0x8000u) stats_.telemetry_lost += gap;
      if (t.time_us < last_time_us_ && last_time_us_ - t.time_us > 0x80000000u) ++time_wraps_;
    }
    last_tel_seq_ = f.seq;
    last_time_us_ = t.time_us;
    TelemetrySample s;
    s.t = t;
    s.seq = f.seq;
    s.device_time = (static_cast<double>(time_wraps_) * 4294967296.0 + t.time_us) * 1e-6;
    s.host_time = now_seconds();
    const Vec2<double> q_dot(t.q_dot[0], t.q_dot[1]);
    const Vec2<double> theta = transmission_.joint_angles(Vec2<double>(t.q[0], t.q[1]));
    s.theta = theta;
    s.x = finger_.forward(theta);
    s.theta_dot = transmission_.joint_velocities(q_dot);
    s.x_dot = finger_.jacobian(theta) * s.theta_dot;
    s.desired = desired_;
    s.desired_kind = desired_kind_;
    latest_ = s;
    have_latest_ = true;
    if (recording_ && record_.size() < 10000000u) record_.push_back(s);
    cv_.notify_all();
    return;
  }
  for (std::uint16_t w : waiting_)
    if (w == f.seq) {
      replies_.push_back(f);
      if (replies_.size() > 64) replies_.pop_front();
      cv_.notify_all();
      return;
    }
  if (f.type != p::MsgType::kPong) ++stats_.unmatched_replies;  // heartbeats expect none
}

void FingerLink::reader_loop() {
  p::FrameReader reader;
  std::uint8_t buf[4096];
  while (!stop_.load()) {
    pollfd fds[2] = {{fd_, POLLIN, 0}, {wake_[0], POLLIN, 0}};
    int wait_ms = 20;
    if (heartbeat_on_.load() && options_.heartbeat > 0) {
      const double due = last_tx_.load() + options_.heartbeat - now_seconds();
      wait_ms = due <= 0 ? 0 : (due < 0.02 ? static_cast<int>(due * 1000) + 1 : 20);
    }
    const int r = ::poll(fds, 2, wait_ms);
    if (stop_.load()) break;
    if (r < 0 && errno != EINTR) {
      mark_disconnected();
      break;
    }
    if (r > 0 && (fds[0].revents & POLLIN)) {
      const ssize_t n = ::read(fd_, buf, sizeof(buf));
      if (n > 0) {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.bytes_rx += static_cast<std::uint64_t>(n);
        p::Frame f;
        Status err = Status::kOk;
        for (ssize_t i = 0; i < n; ++i) {
          const auto res = reader.push(buf[i], &f, &err);
          if (res == p::FrameReader::Result::kFrame) {
            ++stats_.frames_rx;
            on_frame(f);
          } else if (res == p::FrameReader::Result::kError) {
            ++stats_.bad_frames;
          }
        }
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        mark_disconnected();
        break;
      }
    } else if (r > 0 && (fds[0].revents & (POLLHUP | POLLERR | POLLNVAL))) {
      mark_disconnected();
      break;
    }
    if (heartbeat_on_.load() && options_.heartbeat > 0 &&
        now_seconds() - last_tx_.load() >= options_.heartbeat) {
      p::Frame ping;
      ping.type = p::MsgType::kPing;
      ping.seq = 0;  // heartbeats use seq 0, which requests never use
      ping.length = 0;
      write_frame(ping);
    }
  }
}

}  // namespace qdd::serial
