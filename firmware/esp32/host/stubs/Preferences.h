#pragma once
// Host stand-in for Arduino-ESP32's Preferences (NVS key-value storage), written by the project
// for the host check: the subset the ESP32 layer uses, with the behaviour it relies on (a
// read-only begin() fails when the namespace was never written; getBytes() reads nothing into
// a buffer too small). The bytes live in the board model's flash (../board_model.cpp), which
// outlives a power-up: a file when the scenario names one.

#include <cstddef>
#include <string>

class Preferences {
 public:
  bool begin(const char* name, bool read_only = false, const char* partition_label = nullptr);
  void end();
  std::size_t putBytes(const char* key, const void* value, std::size_t len);
  std::size_t getBytesLength(const char* key);
  std::size_t getBytes(const char* key, void* buf, std::size_t max_len);
  bool remove(const char* key);

 private:
  std::string ns_;
  bool open_ = false;
  bool read_only_ = false;
};
