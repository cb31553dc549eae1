// Serial client of one finger: termios, reader thread, request/reply with re-sends, heartbeat,
// telemetry -> FingerReport, recording, and the trajectory feeder (see finger_link.hpp).
#include "serial/finger_link.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <iterator>
#include <cstdio>
#include <cstring>
#include <thread>
#include <utility>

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
    case LinkStatus::kSilent: return "silent";
  }
  return "unknown";
}

namespace {

struct BaudEntry {
  double baud;
  speed_t code;
};
constexpr BaudEntry kBauds[] = {{9600, B9600},       {19200, B19200},     {38400, B38400},
                                {57600, B57600},     {115200, B115200},   {230400, B230400},
                                {460800, B460800},   {500000, B500000},   {921600, B921600},
                                {1000000, B1000000}, {2000000, B2000000}};

// Only called after baud_supported().
speed_t speed_of(double baud) {
  for (const BaudEntry& e : kBauds)
    if (e.baud == baud) return e.code;
  return B921600;
}

// Sequence numbers wrap: seq `s` has been reached by `now` when it lies within half the range
// behind it.
bool reached(std::uint16_t now, std::uint16_t s) {
  return static_cast<std::uint16_t>(now - s) < 0x8000u;
}

// Which commands end a running trajectory (the feeder stops too) and which are answered by a
// plain Ack: the interface table's rules (p::ends_trajectory, p::answered_by_ack).
using p::answered_by_ack;
using p::ends_trajectory;

constexpr int kHandshakeSends = 8;                // Hello and SetTelemetry at connect
constexpr double kLivenessPoll = 0.01;            // s between liveness checks in a wait
constexpr std::size_t kAppliedSeenMax = 32;       // waited-for seqs remembered as applied
constexpr double kFeedResend = 0.02;              // s before the feeder re-sends its append
constexpr double kMinResend = 0.01;               // s: the shortest re-send interval

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g s", s);
  return buf;
}

constexpr std::size_t kRecordReserve = 20000;     // rows (20 s at 1 kHz) reserved at start
constexpr std::size_t kRecordMaxRows = 10000000;  // bound on one recording (~2.8 h at 1 kHz)

}  // namespace

bool baud_supported(double baud) {
  for (const BaudEntry& e : kBauds)
    if (e.baud == baud) return true;
  return false;
}

const char* supported_bauds() {
  return "9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000 or "
         "2000000";
}


double telemetry_capacity(double baud, std::uint32_t columns) {
  // A frame on the wire at 10 bits per byte (8N1).
  const double bytes = static_cast<double>(p::wire_bytes(p::telemetry_payload_size(columns)));
  return baud > 0 ? 0.8 * baud / 10.0 / bytes : 0.0;
}

double telemetry_rate_for(double impedance_rate, double baud, std::uint32_t columns) {
  const double carried = telemetry_capacity(baud, columns);
  if (!(impedance_rate > 0) || !(carried > 0)) return 0.0;
  const double n = std::ceil(impedance_rate / carried - 1e-9);
  return impedance_rate / (n < 1.0 ? 1.0 : n);
}

LinkStatus FingerLink::open(const std::string& port, const LinkOptions& options,
                            const HandConfig<float>& config, std::string* error) {
  close();
  options_ = options;
  if (!baud_supported(options.baud)) {
    *error = "baud " + std::to_string(options.baud) + ": not a rate the port can be set to; " +
             "use " + supported_bauds();
    return LinkStatus::kOpenFailed;
  }
  if (set_config(config) != Status::kOk) {
    *error = "the hand description's transmission or finger geometry is invalid";
    return LinkStatus::kOpenFailed;
  }
  fd_ = ::open(port.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    *error = "cannot open serial port " + port + ": " + std::strerror(errno);
    return LinkStatus::kOpenFailed;
  }
  // One client per port: a second Hand (a notebook cell run twice) gets a clear error instead
  // of stealing the session. flock is advisory, so it holds for root too (TIOCEXCL does not).
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    *error = "serial port " + port + " is in use by another client (a Hand or a program that " +
             "holds it open); close that first" +
             (errno == EWOULDBLOCK ? std::string() : std::string(": ") + std::strerror(errno));
    ::close(fd_);
    fd_ = -1;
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
    frame_reader_.reset();
    replies_.clear();
    waiting_.clear();
    applied_seen_.clear();
    have_rtt_ = false;
    telemetry_hz_ = 0;
    opened_at_ = now_seconds();
    have_latest_ = false;
    telemetry_asked_ = options.telemetry_rate;
    layout_ = 0;
    std::fill(std::begin(layout_known_), std::end(layout_known_), false);
    telemetry_columns_ = options.telemetry_columns;
    recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
    stats_ = LinkStats{};
    applied_any_ = false;
    time_wraps_ = 0;
    last_time_us_ = 0;
    feed_queue_.clear();
    feed_pending_ = false;
    feeding_ = false;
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
  // The handshake and the rate request are re-sent, more often than a command, when a noisy
  // line eats them.
  LinkStatus s = LinkStatus::kTimeout;
  {
    std::uint8_t payload[p::kHelloSize];
    p::Writer w(payload, sizeof(payload));
    hello.encode(w);
    s = request_sends(p::MsgType::kHello, payload, w.size(), &reply, &device_status, error,
                      nullptr, 2.0 * options_.timeout, kHandshakeSends);
  }
  if (s == LinkStatus::kRefused && device_status == Status::kVersionMismatch) {
    // A device of protocol 4 or later names its version in the Error's detail; one before
    // leaves it 0.
    p::AckMsg why;
    const bool named = p::unpack(reply, &why) && why.detail != 0;
    *error = port + ": the device's firmware speaks protocol version " +
             (named ? std::to_string(why.detail) : std::string("3 or older")) +
             ", this client speaks " + std::to_string(p::kProtocolVersion) +
             ": flash the firmware of this qddhand release (firmware/esp32/README.md) or use "
             "the qddhand release that matches the device";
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
  s = subscribe(options.telemetry_rate, options.telemetry_columns, kHandshakeSends,
                &device_status, error);
  if (s != LinkStatus::kOk) {
    *error = port + ": " + *error;
    close();
    return s;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    opened_at_ = now_seconds();  // liveness counts from here
  }
  return LinkStatus::kOk;
}

void FingerLink::close() {
  if (fd_ < 0) return;
  if (!disconnected_.load()) {
    // Best effort: leave the finger limp and quiet (no waiting: the device may be gone).
    std::lock_guard<std::mutex> wlock(write_mutex_);
    p::Frame f;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      f.type = p::MsgType::kSetIdle;
      f.seq = take_seq();
      f.length = 0;
      feed_queue_.clear();
      feed_pending_ = false;
      feeding_ = false;
    }
    write_locked(f);
    p::SetTelemetryMsg tel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      p::pack(p::MsgType::kSetTelemetry, take_seq(), tel, &f);
    }
    write_locked(f);
  }
  stop_.store(true);
  const std::uint8_t b = 1;
  if (wake_[1] >= 0) (void)!::write(wake_[1], &b, 1);
  if (reader_.joinable()) reader_.join();
  for (int& fd : wake_) {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
  {
    std::lock_guard<std::mutex> wlock(write_mutex_);
    ::close(fd_);
    fd_ = -1;
  }
  disconnected_.store(true);
  cv_.notify_all();
}

Status FingerLink::set_config(const HandConfig<float>& config) {
  Transmission<float> tr;
  Finger2R<float> finger;
  Status s = Transmission<float>::create(config.transmission.n1, config.transmission.n2, &tr);
  if (s == Status::kOk) s = make_finger(config, &finger);
  if (s != Status::kOk) return s;
  std::lock_guard<std::mutex> lock(mutex_);
  config_ = config;
  transmission_ = tr;
  finger_ = finger;
  return Status::kOk;
}

HandConfig<float> FingerLink::config() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return config_;
}

std::uint16_t FingerLink::take_seq() {
  const std::uint16_t s = seq_++;
  if (seq_ == 0) seq_ = 1;  // 0 is the heartbeat's
  return s;
}

std::uint16_t FingerLink::next_seq() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return seq_;
}

bool FingerLink::write_locked(const p::Frame& f) {
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  if (p::encode_frame(f, wire, sizeof(wire), &n) != Status::kOk) return false;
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

bool FingerLink::write_frame(const p::Frame& f) {
  std::lock_guard<std::mutex> lock(write_mutex_);
  return write_locked(f);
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
                               std::uint16_t* seq, double timeout) {
  if (timeout < 0) timeout = options_.timeout;
  const int retries = options_.retries < 0 ? 0 : (options_.retries > 50 ? 50 : options_.retries);
  return request_sends(type, payload, n, reply, device_status, error, seq, timeout,
                       1 + retries);
}

LinkStatus FingerLink::request_sends(p::MsgType type, const std::uint8_t* payload,
                                     std::size_t n, p::Frame* reply, Status* device_status,
                                     std::string* error, std::uint16_t* seq_out,
                                     double timeout, int sends) {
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
  if (sends < 1) sends = 1;
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const auto deadline = start + std::chrono::duration<double>(timeout);
  // Every send carries the same seq: the device answers a repeat of an applied seq without
  // applying it again, so a re-send never doubles a command (docs/protocol.md).
  std::vector<std::uint16_t> seqs;  // the request's seq once it is taken
  seqs.reserve(1);
  std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
  auto unregister = [&]() {  // mutex_ held
    for (std::uint16_t q : seqs) {
      for (auto it = waiting_.begin(); it != waiting_.end(); ++it)
        if (*it == q) {
          waiting_.erase(it);
          break;
        }
      for (auto it = applied_seen_.begin(); it != applied_seen_.end(); ++it)
        if (*it == q) {
          applied_seen_.erase(it);
          break;
        }
    }
  };
  auto take = [&](p::Frame* out) {  // mutex_ held
    for (auto it = replies_.begin(); it != replies_.end(); ++it)
      for (std::uint16_t q : seqs)
        if (it->seq == q) {
          *out = *it;
          replies_.erase(it);
          return true;
        }
    return false;
  };
  auto seen_applied = [&](std::uint16_t* which) {  // mutex_ held
    if (!answered_by_ack(type)) return false;
    for (std::uint16_t q : seqs)
      for (std::uint16_t a : applied_seen_)
        if (a == q) {
          *which = q;
          return true;
        }
    return false;
  };
  p::Frame got;
  bool answered = false, applied = false;
  std::uint16_t applied_seq = 0;
  for (int k = 0; k < sends && !answered && !applied; ++k) {
    if (k > 0) {
      ++stats_.resends;  // mutex_ held (from the wait below)
      lock.unlock();
    }
    bool written = false;
    {
      std::lock_guard<std::mutex> wlock(write_mutex_);
      {
        std::lock_guard<std::mutex> l(mutex_);
        if (seqs.empty()) {
          f.seq = take_seq();
          seqs.push_back(f.seq);
          waiting_.push_back(f.seq);
        }
        ++stats_.commands;
        if (ends_trajectory(type)) {
          feed_queue_.clear();
          feed_pending_ = false;
          feeding_ = false;
        }
      }
      written = write_locked(f);
    }
    lock.lock();
    if (!written && disconnected_.load()) break;
    // Re-send after the retransmission timeout (RFC 6298 style: srtt + 4 rttvar from answers
    // to first sends, at least kMinResend), never later than this send's even share of the
    // timeout; the last send waits until the deadline.
    const auto sent_at = clock::now();
    const double share = timeout * (k + 1) / sends;
    double rto = have_rtt_ ? srtt_ + 4.0 * rttvar_ : timeout / sends;
    if (rto < kMinResend) rto = kMinResend;
    const auto even = start + std::chrono::duration<double>(share);
    const auto adaptive = sent_at + std::chrono::duration<double>(rto);
    const auto until = k + 1 == sends ? deadline : (adaptive < even ? adaptive : even);
    while (!(answered = take(&got)) && !(applied = seen_applied(&applied_seq))) {
      if (disconnected_.load()) break;
      if (cv_.wait_until(lock, until) == std::cv_status::timeout) {
        answered = take(&got);
        if (!answered) applied = seen_applied(&applied_seq);
        break;
      }
    }
    if (answered && k == 0) {  // Karn: only an unambiguous sample counts
      const double rtt = std::chrono::duration<double>(clock::now() - sent_at).count();
      if (!have_rtt_) {
        srtt_ = rtt;
        rttvar_ = rtt / 2;
        have_rtt_ = true;
      } else {
        rttvar_ = 0.75 * rttvar_ + 0.25 * std::fabs(srtt_ - rtt);
        srtt_ = 0.875 * srtt_ + 0.125 * rtt;
      }
    }
    if (disconnected_.load() && !answered && !applied) break;
  }
  if (!lock.owns_lock()) lock.lock();
  unregister();
  if (seq_out && !seqs.empty()) *seq_out = answered ? got.seq : (applied ? applied_seq : seqs.back());
  if (!answered && !applied) {
    if (disconnected_.load()) {
      *error = "the device disconnected while waiting for an answer";
      return LinkStatus::kDisconnected;
    }
    std::string why;
    const bool silent = alive_locked(&why) == LinkStatus::kSilent;
    *error = "no answer within " + seconds_text(timeout) + " (" + std::to_string(sends) +
             (sends == 1 ? " send" : " sends") +
             "); it may still have been applied: the command may have arrived and only its "
             "answer been lost (sending it again is safe: the device applies a repeat of an "
             "applied command only once)" +
             (silent ? "; " + why : std::string());
    return LinkStatus::kTimeout;
  }
  if (applied) {  // the Ack was lost, telemetry shows the command in effect
    last_applied_ = applied_seq;
    applied_any_ = true;
    return LinkStatus::kOk;
  }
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
      if (*device_status == Status::kOk) *device_status = Status::kBadFrame;  // an Error says so
      *error = std::string("device refused: ") + status_name(*device_status);
      return LinkStatus::kRefused;
    }
  }
  if (got.type == p::MsgType::kAck ||
      (got.type == p::MsgType::kParamValue && type == p::MsgType::kSetParam)) {
    std::lock_guard<std::mutex> relock(mutex_);  // it moved the device's ack_seq
    last_applied_ = got.seq;
    applied_any_ = true;
  }
  return LinkStatus::kOk;
}

LinkStatus FingerLink::param(bool set, std::uint16_t reg, float* value, Status* device_status,
                             std::string* error) {
  p::Frame reply;
  LinkStatus s = LinkStatus::kOk;
  if (set) {
    p::ParamMsg m;
    m.reg = reg;
    m.value = *value;
    s = request_msg(p::MsgType::kSetParam, m, &reply, device_status, error);
  } else {
    p::GetParamMsg m;
    m.reg = reg;
    s = request_msg(p::MsgType::kGetParam, m, &reply, device_status, error);
  }
  if (s != LinkStatus::kOk) return s;
  p::ParamMsg back;
  if (reply.type != p::MsgType::kParamValue || !p::unpack(reply, &back) || back.reg != reg) {
    *error = "malformed parameter reply";
    return LinkStatus::kBadReply;
  }
  *value = back.value;
  if (!set) return LinkStatus::kOk;
  std::size_t count = 0;
  const ConfigField<float>* fields = config_fields<float>(&count);
  if (reg >= count) return LinkStatus::kOk;  // the device knows more registers than we do
  HandConfig<float> cfg = config();
  fields[reg].ref(cfg) = back.value;
  set_config(cfg);  // the device validated the whole description
  if (std::strcmp(fields[reg].name, "control.impedance_rate") == 0)
    device_.impedance_rate = back.value;  // what telemetry rates now divide
  if (std::strcmp(fields[reg].name, "control.impedance_rate") == 0 &&
      telemetry_asked_ == kTelemetryEveryTick) {
    // "Every tick" follows the new impedance rate (the device keeps a rate in Hz).
    Status st = Status::kOk;
    const LinkStatus t = subscribe(kTelemetryEveryTick, telemetry_columns(), 1, &st, error);
    if (t != LinkStatus::kOk) {
      *device_status = st;
      *error = "telemetry rate after the new impedance rate: " + *error;
      return t;
    }
  }
  return LinkStatus::kOk;
}

LinkStatus FingerLink::follow(const std::vector<p::TrajSegmentMsg>& path,
                              const p::TrajStartMsg& start, Status* device_status,
                              std::string* error, int* failed_segment) {
  *failed_segment = -1;
  *device_status = Status::kOk;
  if (path.empty()) {
    *device_status = Status::kOutOfRange;
    *error = "the path has no segments";
    return LinkStatus::kRefused;
  }
  std::uint16_t clear_seq = 0;
  LinkStatus s = request(p::MsgType::kTrajClear, nullptr, 0, nullptr, device_status, error,
                         &clear_seq);  // also stops the feeder of an earlier path
  if (s != LinkStatus::kOk) return s;
  // The ring's room, from the first telemetry that shows the clear (-1: no telemetry).
  int room = -1;
  if (options_.telemetry_rate != 0) {
    FingerSample after;
    if (wait_ack_seq(clear_seq, options_.timeout, &after) == LinkStatus::kOk)
      room = after.report.trajectory_free;
  }
  if (start.loop && room >= 0 && path.size() > static_cast<std::size_t>(room)) {
    *device_status = Status::kBufferTooSmall;
    *error = "a looping path must fit the ring: " + std::to_string(path.size()) +
             " segments, the ring takes " + std::to_string(room);
    return LinkStatus::kRefused;
  }
  std::size_t sent = 0;
  for (; sent < path.size() && (room < 0 || sent < static_cast<std::size_t>(room)); ++sent) {
    s = request_msg(p::MsgType::kTrajAppend, path[sent], nullptr, device_status, error);
    if (s == LinkStatus::kRefused && *device_status == Status::kBufferTooSmall && room < 0 &&
        sent > 0 && !start.loop)
      break;  // ring full (room unknown without telemetry): the feeder takes the rest
    if (s != LinkStatus::kOk) {
      *failed_segment = static_cast<int>(sent);
      return s;
    }
  }
  if (sent < path.size() && options_.telemetry_rate == 0) {
    *device_status = Status::kBufferTooSmall;
    *error = "a path longer than the ring needs telemetry to stream (telemetry_rate is 0)";
    return LinkStatus::kRefused;
  }
  std::uint16_t start_seq = 0;
  s = request_msg(p::MsgType::kTrajStart, start, nullptr, device_status, error, &start_seq);
  if (s != LinkStatus::kOk) return s;
  std::lock_guard<std::mutex> lock(mutex_);
  feed_queue_.assign(path.begin() + static_cast<std::ptrdiff_t>(sent), path.end());
  feed_pending_ = false;
  feed_frame_.seq = start_seq;  // "the previous append" for the first room check
  feed_start_seq_ = start_seq;
  feeding_ = !feed_queue_.empty();
  return LinkStatus::kOk;
}

std::size_t FingerLink::feed_queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return feed_queue_.size();
}

bool FingerLink::latest(FingerSample* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!have_latest_) return false;
  *out = latest_;
  return true;
}

double FingerLink::stale_after() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const double watchdog = static_cast<double>(config_.control.watchdog_timeout);
  const double three = telemetry_hz_ > 0 ? 3.0 / telemetry_hz_ : 0.0;
  return watchdog > three ? watchdog : three;
}

double FingerLink::telemetry_rate() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return telemetry_hz_;
}

std::uint32_t FingerLink::telemetry_columns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return telemetry_columns_;
}

LinkStatus FingerLink::set_telemetry(double rate, std::uint32_t columns, Status* device_status,
                                     std::string* error) {
  const LinkStatus s = subscribe(rate, columns, 1, device_status, error);
  if (s == LinkStatus::kOk) {
    std::lock_guard<std::mutex> lock(mutex_);
    telemetry_asked_ = rate;
  }
  return s;
}

// Asks for a rate and columns under a new layout tag. The tag's columns are known before the
// request leaves, so the first frame of the new layout decodes; frames of the old one still in
// flight decode with theirs.
LinkStatus FingerLink::subscribe(double rate, std::uint32_t columns, int sends,
                                 Status* device_status, std::string* error) {
  if ((columns & ~p::kAllTelemetryColumns) != 0) {
    *device_status = Status::kOutOfRange;
    *error = "telemetry columns: bits beyond the table's " +
             std::to_string(p::kTelemetryColumnCount) + " columns";
    return LinkStatus::kRefused;
  }
  const double impedance_rate = static_cast<double>(device_.impedance_rate);
  const double capacity = telemetry_capacity(options_.baud, columns);
  p::SetTelemetryMsg tel;
  tel.columns = columns;
  if (rate == kTelemetryEveryTick) {
    tel.rate_hz = static_cast<float>(telemetry_rate_for(impedance_rate, options_.baud, columns));
  } else if (!(rate >= 0) || rate > capacity * (1.0 + 1e-9)) {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "telemetry rate %.6g Hz: %zu-byte frames of these columns fit at most %.6g Hz "
                  "at %.6g baud; ask a lower rate, fewer columns or a higher baud",
                  rate, p::wire_bytes(p::telemetry_payload_size(columns)), capacity,
                  options_.baud);
    *device_status = Status::kOutOfRange;
    *error = buf;
    return LinkStatus::kRefused;
  } else {
    tel.rate_hz = static_cast<float>(rate);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tel.layout = ++layout_;
    layout_columns_[tel.layout] = columns;
    layout_known_[tel.layout] = true;
  }
  std::uint8_t payload[p::kSetTelemetrySize];
  p::Writer w(payload, sizeof(payload));
  tel.encode(w);
  const LinkStatus s = request_sends(p::MsgType::kSetTelemetry, payload, w.size(), nullptr,
                                     device_status, error, nullptr, 2.0 * options_.timeout, sends);
  if (s != LinkStatus::kOk) {
    *error = "telemetry at " + std::to_string(tel.rate_hz) + " Hz refused (" + *error +
             "; at most the device's impedance rate, " + std::to_string(impedance_rate) + " Hz)";
    return s;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  telemetry_hz_ = tel.rate_hz;
  telemetry_columns_ = columns;
  if (!recorder_.recording())
    recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(columns));
  return LinkStatus::kOk;
}

LinkStatus FingerLink::alive(std::string* why) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return alive_locked(why);
}

LinkStatus FingerLink::alive_locked(std::string* why) const {
  if (fd_ < 0 || disconnected_.load()) {
    if (why) *why = "the device is disconnected (hang-up, I/O error or closed)";
    return LinkStatus::kDisconnected;
  }
  if (!(telemetry_hz_ > 0)) return LinkStatus::kOk;  // nothing to expect
  const double watchdog = static_cast<double>(config_.control.watchdog_timeout);
  const double limit = watchdog > 3.0 / telemetry_hz_ ? watchdog : 3.0 / telemetry_hz_;
  const double last = have_latest_ ? latest_.host_time : opened_at_;
  const double age = now_seconds() - last;
  if (age <= limit) return LinkStatus::kOk;
  if (why) {
    *why = "no telemetry for " + seconds_text(age) + ", more than " + seconds_text(limit) +
           " (the watchdog period): the finger is unplugged, unpowered or reset, or its line "
           "is down";
    if (have_latest_)
      *why += "; the last frame was at device time " + seconds_text(latest_.device_time);
  }
  return LinkStatus::kSilent;
}

template <class Pred>
LinkStatus FingerLink::wait_for(std::unique_lock<std::mutex>& lock, double timeout, Pred pred) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + std::chrono::duration<double>(timeout);
  const auto poll = std::chrono::duration_cast<clock::duration>(
      std::chrono::duration<double>(kLivenessPoll));
  while (!pred()) {
    const LinkStatus a = alive_locked(nullptr);
    if (a != LinkStatus::kOk) return a;
    const auto now = clock::now();
    if (now >= deadline) return LinkStatus::kTimeout;
    cv_.wait_until(lock, now + poll < deadline ? now + poll : deadline);
  }
  return LinkStatus::kOk;
}

LinkStatus FingerLink::wait_device_time(double device_time, double timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  return wait_for(lock, timeout,
                  [&]() { return have_latest_ && latest_.device_time >= device_time; });
}

LinkStatus FingerLink::wait_ack_seq(std::uint16_t seq, double timeout, FingerSample* out) {
  std::unique_lock<std::mutex> lock(mutex_);
  const LinkStatus s =
      wait_for(lock, timeout, [&]() { return have_latest_ && reached(latest_.ack_seq, seq); });
  if (s == LinkStatus::kOk && out) *out = latest_;
  return s;
}

LinkStatus FingerLink::wait_applied(double timeout, FingerSample* out) {
  std::uint16_t seq = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!applied_any_) {
      if (out && have_latest_) *out = latest_;
      return LinkStatus::kOk;
    }
    seq = last_applied_;
  }
  return wait_ack_seq(seq, timeout, out);
}

void FingerLink::start_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
  recorder_.start(kRecordReserve);
}

record::FingerRecorder FingerLink::stop_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  recorder_.stop();
  record::FingerRecorder out = std::move(recorder_);
  recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
  return out;
}

record::FingerRecorder FingerLink::take_recording(std::size_t max_rows) {
  std::lock_guard<std::mutex> lock(mutex_);
  record::FingerRecorder out(record::kSerial, recorder_.column_set());
  recorder_.take(&out, max_rows);
  return out;
}

void stop_recordings(FingerLink& left, FingerLink& right, record::FingerRecorder out[2]) {
  const double rate = std::fmin(left.telemetry_rate(), right.telemetry_rate());
  const double wait = std::fmin(0.1, std::fmax(0.005, rate > 0.0 ? 3.0 / rate : 0.0));
  const double until = now_seconds() + wait;
  while (left.recorded_rows() != right.recorded_rows() && now_seconds() < until)
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  out[0] = left.stop_recording();
  out[1] = right.stop_recording();
}

std::size_t FingerLink::recorded_rows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return recorder_.rows();
}

LinkStats FingerLink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void FingerLink::on_telemetry(const p::Frame& f, bool can_feed, std::vector<p::Frame>* out) {
  p::Telemetry t;
  // The frame's layout tag says which columns it holds (offset 10 of the payload).
  const std::uint8_t layout = f.length > 10 ? f.payload[10] : 0;
  if (!layout_known_[layout]) {
    ++stats_.telemetry_unknown_layout;
    return;
  }
  t.columns = layout_columns_[layout];
  if (!p::unpack(f, &t)) {
    ++stats_.bad_frames;
    return;
  }
  ++stats_.telemetry;
  if (have_latest_) {
    const std::uint16_t gap = static_cast<std::uint16_t>(f.seq - last_tel_seq_ - 1);
    if (gap < 0x8000u) stats_.telemetry_lost += gap;
    telemetry_count_ += gap < 0x8000u ? gap + 1u : 1u;  // unwraps the u16 seq
    if (t.time_us < last_time_us_ && last_time_us_ - t.time_us > 0x80000000u) ++time_wraps_;
  } else {
    telemetry_count_ = f.seq;
  }
  last_tel_seq_ = f.seq;
  last_time_us_ = t.time_us;
  // A command waited for whose seq this frame shows applied: its Ack may be lost, the
  // request still succeeds (request_sends).
  for (std::uint16_t w : waiting_)
    if (w == t.ack_seq) {
      if (applied_seen_.size() >= kAppliedSeenMax) applied_seen_.erase(applied_seen_.begin());
      applied_seen_.push_back(w);
      break;
    }
  FingerSample& s = latest_;
  p::report_from_telemetry(t, transmission_, finger_, &s.report);
  // Not carried: the thermal budget, a function of the temperature and the description (NaN
  // when the temperature column is not subscribed: no budget stands for an unknown winding).
  for (int m = 0; m < 2; ++m)
    s.report.thermal_budget[m] = std::isnan(s.report.temperature[m])
                                     ? s.report.temperature[m]
                                     : thermal_budget(config_, s.report.temperature[m]);
  s.report.tick = telemetry_count_;  // telemetry has no tick: the frame count stands for it
  s.device_time = (static_cast<double>(time_wraps_) * 4294967296.0 + t.time_us) * 1e-6;
  s.host_time = now_seconds();
  s.seq = f.seq;
  s.ack_seq = t.ack_seq;
  const float* link = t.at(p::TelemetryColumn::kLink);
  s.rx_ok = std::isnan(link[0]) ? 0 : static_cast<std::uint16_t>(link[0]);
  s.rx_bad = std::isnan(link[1]) ? 0 : static_cast<std::uint16_t>(link[1]);
  s.columns = t.columns;
  have_latest_ = true;
  if (recorder_.recording() && recorder_.rows() < kRecordMaxRows)
    recorder_.add(s.device_time, s.report, nullptr);
  if (feeding_) feed(t, can_feed, out);
  cv_.notify_all();
}

void FingerLink::on_frame(const p::Frame& f, bool can_feed, std::vector<p::Frame>* out) {
  if (f.type == p::MsgType::kTelemetry) return on_telemetry(f, can_feed, out);
  for (std::uint16_t w : waiting_)
    if (w == f.seq) {
      replies_.push_back(f);
      if (replies_.size() > 64) replies_.pop_front();
      cv_.notify_all();
      return;
    }
  if (f.type == p::MsgType::kPong) return;  // heartbeats expect none
  p::AckMsg a;
  if (feed_pending_ && f.seq == feed_frame_.seq && f.type == p::MsgType::kAck &&
      p::unpack(f, &a)) {
    feed_pending_ = false;  // answered: the next segment may go
    if (a.status == static_cast<std::uint8_t>(Status::kBufferTooSmall)) {
      feed_queue_.push_front(feed_segment_);  // no room after all: it goes again later
    } else if (a.status != 0) {
      ++stats_.feed_refused;  // a bad segment: dropped, the ring plays on
    }
    return;
  }
  ++stats_.unmatched_replies;
}

// The feeder, stop-and-wait: one TrajAppend in flight at a time, so the segments reach the ring
// in order. It is sent when telemetry that has seen the previous one (its ack_seq) shows a free
// slot, and sent again, with the same seq, when neither its Ack nor telemetry showing it
// applied came within kFeedResend (the device applies a repeat only once).
void FingerLink::feed(const p::Telemetry& t, bool can_feed, std::vector<p::Frame>* out) {
  if (!reached(t.ack_seq, feed_start_seq_)) return;  // this frame predates the start
  if (feed_pending_ && t.ack_seq == feed_frame_.seq) feed_pending_ = false;  // Ack lost
  if ((t.flags & kReportTrajectory) == 0) {
    // The ring stopped: another command, a fault, or it ran dry before we caught up.
    if (!feed_queue_.empty() || feed_pending_) ++stats_.feed_underruns;
    feed_queue_.clear();
    feed_pending_ = false;
    feeding_ = false;
    return;
  }
  if (!can_feed) return;
  const double now = now_seconds();
  if (feed_pending_) {
    if (now - feed_sent_at_ >= kFeedResend) {
      out->push_back(feed_frame_);
      feed_sent_at_ = now;
      ++stats_.resends;
      ++stats_.commands;
    }
    return;
  }
  if (feed_queue_.empty()) {
    feeding_ = false;
    return;
  }
  // Room only from a frame taken after the last append was applied (an older snapshot does
  // not count its slot yet).
  if (t.trajectory_free == 0 || !reached(t.ack_seq, feed_frame_.seq)) return;
  feed_segment_ = feed_queue_.front();
  feed_queue_.pop_front();
  p::pack(p::MsgType::kTrajAppend, take_seq(), feed_segment_, &feed_frame_);
  feed_pending_ = true;
  feed_sent_at_ = now;
  out->push_back(feed_frame_);
  ++stats_.feed_sent;
  ++stats_.commands;
}

void FingerLink::ingest(const std::uint8_t* data, std::size_t n) {
  // The feeder writes only when the port is free right now (a request being written holds
  // it): its frames then take their seqs and leave in order, and the reader never waits for
  // the writer.
  std::unique_lock<std::mutex> wlock(write_mutex_, std::try_to_lock);
  ingest_out_.clear();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.bytes_rx += static_cast<std::uint64_t>(n);
    p::Frame f;
    Status err = Status::kOk;
    for (std::size_t i = 0; i < n; ++i) {
      const auto res = frame_reader_.push(data[i], &f, &err);
      if (res == p::FrameReader::Result::kFrame) {
        ++stats_.frames_rx;
        on_frame(f, wlock.owns_lock(), &ingest_out_);
      } else if (res == p::FrameReader::Result::kError) {
        ++stats_.bad_frames;
      }
    }
  }
  for (const p::Frame& a : ingest_out_) write_locked(a);
}

void FingerLink::reader_loop() {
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
        ingest(buf, static_cast<std::size_t>(n));
      } else if (n < 0 ? (errno != EAGAIN && errno != EINTR)
                       : (fds[0].revents & (POLLHUP | POLLERR)) != 0) {
        // A raw tty with VMIN = 0 may read 0 bytes with nothing wrong: only an error or a
        // hang-up reported by poll() means the device is gone.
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
