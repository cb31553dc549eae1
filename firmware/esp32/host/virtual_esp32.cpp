// One virtual finger that runs the ESP32 layer (firmware/esp32/src against SimpleFOC, on the
// board model over the simulated plant) behind a pseudo-terminal, in real time after boot: the
// code a user flashes, reachable by Hand.connect and the HIL suite like a real finger.
// Usage: esp32-virtual-finger-left [--nvs FILE]  (or -right) -- prints "PORT <path>" once it
// has booted, then serves until SIGINT/SIGTERM (or its task watchdog resets the chip). FILE
// holds the board's NVS across runs (a calibration the PC stores there is used at the next
// start, as on the chip); without it the flash starts empty each time.
#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "board_model.hpp"
#include "firmware.hpp"

void setup();
void loop();
Firmware& qdd_firmware();

namespace {
volatile sig_atomic_t stop_requested = 0;
void on_signal(int) { stop_requested = 1; }

// A raw pseudo-terminal whose slave end stays open here, so the master never reads EIO while
// no client has it open.
bool open_pty(int* master, int* hold, char* name, std::size_t cap) {
  *master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (*master < 0 || ::grantpt(*master) != 0 || ::unlockpt(*master) != 0) return false;
  if (::ptsname_r(*master, name, cap) != 0) return false;
  *hold = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (*hold < 0) return false;
  termios tio{};
  if (::tcgetattr(*hold, &tio) != 0) return false;
  ::cfmakeraw(&tio);
  return ::tcsetattr(*hold, TCSANOW, &tio) == 0;
}
}  // namespace

int main(int argc, char** argv) {
  ::signal(SIGINT, on_signal);
  ::signal(SIGTERM, on_signal);
  ::signal(SIGPIPE, SIG_IGN);
  hostboard::Board& board = hostboard::Board::get();
  hostboard::BoardOptions options;
  options.log_to_serial = true;  // as on the chip: the client meets the boot log before a frame
  if (argc == 3 && std::strcmp(argv[1], "--nvs") == 0) {
    options.nvs_path = argv[2];
  } else if (argc != 1) {
    std::fprintf(stderr, "usage: %s [--nvs FILE]\n", argv[0]);
    return 2;
  }
  board.reset(options);
  setup();  // simulated time, as fast as the host runs it (calibration and alignment take ~10 s)
  int master = -1, hold = -1;
  char name[128] = "";
  if (!open_pty(&master, &hold, name, sizeof(name))) {
    std::perror("pty");
    return 1;
  }
  std::printf("PORT %s\n", name);
  std::printf("BOOT %s\n", qdd_firmware().running() ? "ok" : qdd_firmware().why());
  std::fflush(stdout);
  const auto wall0 = std::chrono::steady_clock::now();
  const double sim0 = board.now();
  std::uint8_t buf[512];
  while (!stop_requested && !board.watchdog_reset()) {
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    // Serve the wire: bytes in before the loop runs, bytes out after.
    const ssize_t n = ::read(master, buf, sizeof(buf));
    for (ssize_t k = 0; k < n; ++k) board.serial_rx().push_back(buf[k]);
    while (board.now() - sim0 < wall) {
      loop();
      board.idle_pass();
    }
    std::vector<std::uint8_t>& tx = board.serial_tx();
    if (!tx.empty()) {
      const ssize_t w = ::write(master, tx.data(), tx.size());
      if (w > 0) tx.erase(tx.begin(), tx.begin() + w);
      if (tx.size() > 65536) tx.clear();  // nobody reads: drop, as a full UART would
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ::close(master);
  ::close(hold);
  return 0;
}
