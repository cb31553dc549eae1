// FingerRecorder: rows given up in chunks (streaming to disk) lose and repeat nothing.
#include <gtest/gtest.h>

#include "record/recorder.hpp"

namespace qdd::record {
namespace {

FingerReport report_at(std::uint32_t tick) {
  FingerReport r;
  r.tick = tick;
  r.x = Vec2<float>(0.001f * static_cast<float>(tick), 0.07f);
  return r;
}

TEST(FingerRecorder, TakeGivesUpTheFirstRowsAndKeepsRecordingTheRest) {
  FingerRecorder rec(kMujoco);  // lacks shaft_torque: that column must stay empty throughout
  rec.start(4);
  const PlantTruth truth;
  for (std::uint32_t k = 0; k < 5; ++k) rec.add(1e-3 * k, report_at(k), &truth);
  FingerRecorder first;
  rec.take(&first, 3);
  ASSERT_EQ(first.rows(), 3u);
  EXPECT_EQ(first.backend(), kMujoco);
  EXPECT_FALSE(first.recording());
  EXPECT_TRUE(rec.recording());
  ASSERT_EQ(rec.rows(), 2u);
  rec.add(5e-3, report_at(5), &truth);
  FingerRecorder second;
  rec.take(&second);  // all it holds
  EXPECT_EQ(rec.rows(), 0u);
  ASSERT_EQ(second.rows(), 3u);
  std::vector<double> seq = first.values(Column::kSeq);
  seq.insert(seq.end(), second.values(Column::kSeq).begin(), second.values(Column::kSeq).end());
  ASSERT_EQ(seq.size(), 6u);
  for (std::size_t i = 0; i < seq.size(); ++i) EXPECT_EQ(seq[i], static_cast<double>(i));
  EXPECT_EQ(second.values(Column::kX).size(), 6u);  // width 2
  EXPECT_FLOAT_EQ(static_cast<float>(second.values(Column::kX)[0]), 0.003f);
  EXPECT_DOUBLE_EQ(second.time()[2], 5e-3);
  EXPECT_TRUE(first.values(Column::kShaftTorque).empty());
  EXPECT_TRUE(second.values(Column::kShaftTorque).empty());
}

}  // namespace
}  // namespace qdd::record
