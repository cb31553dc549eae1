#include "record/recorder.hpp"

namespace qdd::record {

void FingerRecorder::start(std::size_t capacity) {
  t_.clear();
  t_.reserve(capacity);
  for (std::size_t k = 0; k < kColumnCount; ++k) {
    columns_[k].clear();
    const ColumnInfo& info = columns()[k];
    if (info.backends & backend_) columns_[k].reserve(capacity * info.width);
  }
  recording_ = true;
}

void FingerRecorder::add(double t, const FingerReport& report, const PlantTruth* truth) {
  if (!recording_) return;
  t_.push_back(t);
  double v[2];
  for (std::size_t k = 0; k < kColumnCount; ++k) {
    const ColumnInfo& info = columns()[k];
    if ((info.backends & backend_) == 0) continue;
    column_values(info.id, report, truth, v);
    columns_[k].push_back(v[0]);
    if (info.width == 2) columns_[k].push_back(v[1]);
  }
}

}  // namespace qdd::record
