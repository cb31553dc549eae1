// The serial client's requests (see finger_link.hpp): the handshake that opens a link, the
// request engine (seqs, re-sends timed from the round trips, answers matched by seq or seen
// applied in telemetry), parameters, the telemetry subscription, liveness and the waits.
#include "serial/finger_link.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>

#include "serial/link_detail.hpp"

namespace qdd::serial {

namespace p = qdd::protocol;
using detail::answered_by_ack;
using detail::ends_trajectory;
using detail::kHandshakeSends;
using detail::kLivenessPoll;
using detail::kMinResend;
using detail::reached;
using detail::seconds_text;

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
  LinkStatus s = open_port(port, error);
  if (s != LinkStatus::kOk) return s;
  reset_session();
  if (!start_reader(port, error)) return LinkStatus::kOpenFailed;
  s = handshake(port, error);
  if (s != LinkStatus::kOk) return s;
  Status device_status = Status::kOk;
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

// The state of a session, reset before the reader starts.
void FingerLink::reset_session() {
  std::lock_guard<std::mutex> lock(mutex_);
  frame_reader_.reset();
  replies_.clear();
  waiting_.clear();
  applied_seen_.clear();
  have_rtt_ = false;
  telemetry_hz_ = 0;
  opened_at_ = now_seconds();
  have_latest_ = false;
  telemetry_asked_ = options_.telemetry_rate;
  layout_ = 0;
  std::fill(std::begin(layout_known_), std::end(layout_known_), false);
  telemetry_columns_ = options_.telemetry_columns;
  recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
  stats_ = LinkStats{};
  applied_any_ = false;
  time_wraps_ = 0;
  last_time_us_ = 0;
  feed_queue_.clear();
  feed_pending_ = false;
  feeding_ = false;
}

// Hello, re-sent up to kHandshakeSends times, and its answer checked: the protocol version
// and the session id. Closes the link on failure.
LinkStatus FingerLink::handshake(const std::string& port, std::string* error) {
  p::Hello hello;
  hello.session_id = options_.session_id != 0
                         ? options_.session_id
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
  return LinkStatus::kOk;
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

LinkStatus FingerLink::request(p::MsgType type, const std::uint8_t* payload, std::size_t n,
                               p::Frame* reply, Status* device_status, std::string* error,
                               std::uint16_t* seq, double timeout) {
  if (timeout < 0) timeout = options_.timeout;
  const int retries = std::clamp(options_.retries, 0, kMaxRetries);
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
  Exchange x;
  if (p::make_frame(type, 0, payload, n, &x.frame) != Status::kOk) {  // never truncate a command
    *error = "payload of " + std::to_string(n) + " bytes exceeds the protocol maximum of " +
             std::to_string(p::kMaxPayload);
    *device_status = Status::kBufferTooSmall;
    return LinkStatus::kRefused;
  }
  if (sends < 1) sends = 1;
  x.seqs.reserve(1);
  std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
  exchange(type, timeout, sends, lock, &x);
  forget_seqs(x.seqs);
  if (seq_out && !x.seqs.empty())
    *seq_out = x.answered ? x.got.seq : (x.applied ? x.applied_seq : x.seqs.back());
  if (!x.answered && !x.applied) {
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
  if (x.applied) {  // the Ack was lost, telemetry shows the command in effect
    last_applied_ = x.applied_seq;
    applied_any_ = true;
    return LinkStatus::kOk;
  }
  lock.unlock();
  if (reply) *reply = x.got;
  return read_answer(type, x.got, device_status, error);
}

// Sends x->frame up to `sends` times within timeout and waits for its answer (or telemetry
// showing it applied); returns with mutex_ held through lock.
void FingerLink::exchange(p::MsgType type, double timeout, int sends,
                          std::unique_lock<std::mutex>& lock, Exchange* x) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const auto deadline = start + std::chrono::duration<double>(timeout);
  // Every send carries the same seq: the device answers a repeat of an applied seq without
  // applying it again, so a re-send never doubles a command (docs/protocol.md).
  p::Frame& f = x->frame;
  for (int k = 0; k < sends && !x->answered && !x->applied; ++k) {
    if (k > 0) {
      ++stats_.resends;  // mutex_ held (from the wait below)
      lock.unlock();
    }
    bool written = false;
    {
      std::lock_guard<std::mutex> wlock(write_mutex_);
      {
        std::lock_guard<std::mutex> l(mutex_);
        if (x->seqs.empty()) {
          f.seq = take_seq();
          x->seqs.push_back(f.seq);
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
    while (!(x->answered = take_reply(x->seqs, &x->got)) &&
           !(x->applied = seen_applied(type, x->seqs, &x->applied_seq))) {
      if (disconnected_.load()) break;
      if (cv_.wait_until(lock, until) == std::cv_status::timeout) {
        x->answered = take_reply(x->seqs, &x->got);
        if (!x->answered) x->applied = seen_applied(type, x->seqs, &x->applied_seq);
        break;
      }
    }
    if (x->answered && k == 0)  // Karn: only an unambiguous sample counts
      add_rtt_sample(std::chrono::duration<double>(clock::now() - sent_at).count());
    if (disconnected_.load() && !x->answered && !x->applied) break;
  }
  if (!lock.owns_lock()) lock.lock();
}

// The request's seqs no longer waited for (mutex_ held).
void FingerLink::forget_seqs(const std::vector<std::uint16_t>& seqs) {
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
}

// Takes the reply to one of seqs into *out, if it came (mutex_ held).
bool FingerLink::take_reply(const std::vector<std::uint16_t>& seqs, p::Frame* out) {
  for (auto it = replies_.begin(); it != replies_.end(); ++it)
    for (std::uint16_t q : seqs)
      if (it->seq == q) {
        *out = *it;
        replies_.erase(it);
        return true;
      }
  return false;
}

// True when telemetry showed one of seqs applied (*which), for a command a plain Ack answers
// (mutex_ held).
bool FingerLink::seen_applied(p::MsgType type, const std::vector<std::uint16_t>& seqs,
                              std::uint16_t* which) const {
  if (!answered_by_ack(type)) return false;
  for (std::uint16_t q : seqs)
    for (std::uint16_t a : applied_seen_)
      if (a == q) {
        *which = q;
        return true;
      }
  return false;
}

// One round trip (s) into the estimate (mutex_ held).
void FingerLink::add_rtt_sample(double rtt) {
  if (!have_rtt_) {
    srtt_ = rtt;
    rttvar_ = rtt / 2;
    have_rtt_ = true;
  } else {
    rttvar_ = 0.75 * rttvar_ + 0.25 * std::fabs(srtt_ - rtt);
    srtt_ = 0.875 * srtt_ + 0.125 * rtt;
  }
}

// What the answer got to a request of this type says (mutex_ not held).
LinkStatus FingerLink::read_answer(p::MsgType type, const p::Frame& got, Status* device_status,
                                   std::string* error) {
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

}  // namespace qdd::serial
