// qddhand-virtual-hand: the virtual hand as a process. Prints the two pty paths (left, right),
// one per line, then runs until SIGINT/SIGTERM or until standard input closes.
#include <poll.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "virtual_hand.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  qdd::virtual_hand::VirtualOptions options;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (key == "--baud") options.baud = v;
    else if (key == "--latency") options.latency = v;
    else if (key == "--drop-rate") options.drop_rate = v;
    else if (key == "--corrupt-rate") options.corrupt_rate = v;
    else if (key == "--seed") options.seed = static_cast<std::uint64_t>(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", key.c_str());
      return 2;
    }
  }
  qdd::virtual_hand::VirtualHand hand(qdd::HandConfig<double>{}, options);
  std::string error;
  if (!hand.start(&error)) {
    std::fprintf(stderr, "virtual hand: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s\n%s\n", hand.port(0).c_str(), hand.port(1).c_str());
  std::fflush(stdout);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  while (!g_stop) {
    pollfd pfd{0, POLLIN, 0};
    if (::poll(&pfd, 1, 200) > 0 && (pfd.revents & (POLLHUP | POLLIN))) {
      char buf[64];
      if (::read(0, buf, sizeof(buf)) <= 0) break;
    }
  }
  hand.stop();
  return 0;
}
