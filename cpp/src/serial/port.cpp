// The serial client's port (see finger_link.hpp): the termios line in raw mode at a supported
// bit rate, one client per port, the self-pipe and the reader thread (reads, the heartbeat,
// hang-ups), bounded writes, and disconnection. What a read holds goes to ingest().
#include "serial/finger_link.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

namespace qdd::serial {

namespace p = qdd::protocol;

double now_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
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

LinkStatus FingerLink::open_port(const std::string& port, std::string* error) {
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
  ::cfsetispeed(&tio, speed_of(options_.baud));
  ::cfsetospeed(&tio, speed_of(options_.baud));
  ::tcsetattr(fd_, TCSANOW, &tio);
  ::tcflush(fd_, TCIOFLUSH);  // stale telemetry from an earlier session
  if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
    *error = std::string("pipe: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return LinkStatus::kOpenFailed;
  }
  return LinkStatus::kOk;
}

bool FingerLink::start_reader(const std::string& port, std::string* error) {
  stop_.store(false);
  disconnected_.store(false);
  heartbeat_on_.store(options_.heartbeat > 0);
  last_tx_.store(now_seconds());
  // A lone delimiter ends whatever partial frame the device might hold.
  const std::uint8_t zero = 0;
  if (::write(fd_, &zero, 1) < 0 && errno != EAGAIN) {
    *error = "cannot write to " + port + ": " + std::strerror(errno);
    close();
    return false;
  }
  reader_ = std::thread(&FingerLink::reader_loop, this);
  return true;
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
