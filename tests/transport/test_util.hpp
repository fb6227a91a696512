// Shared helpers of the transport tests: sample messages, test doubles of the ports, temporary directories
// and bounded waiting (never a wall-clock assertion: a wait only bounds how long a test may hang).
#pragma once

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <filesystem>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "hcm/interface/ports.hpp"
#include "hcm/interface/subsystem_ids.hpp"
#include "hcm/interface/types.hpp"

namespace hcm::transport::testing {

namespace hi = hcm::interface;

// Polls `done` every millisecond, at most `max_polls` times. Returns whether it became true.
inline bool Eventually(const std::function<bool()>& done, int max_polls = 20000) {
  for (int i = 0; i < max_polls; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return done();
}

// A fresh directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("hcm-transport-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  static inline std::atomic<int> counter_{0};
  std::filesystem::path path_;
};

// A full disk, for this process: while alive, no file may grow beyond `bytes` (RLIMIT_FSIZE), so a write
// that would is cut short or fails with EFBIG (SIGXFSZ is ignored meanwhile), just as on a full file system.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &saved_);
    previous_signal_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = saved_;
    limit.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() { Lift(); }
  void Lift() {
    if (lifted_) return;
    lifted_ = true;
    ::setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, previous_signal_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit saved_{};
  void (*previous_signal_)(int) = SIG_DFL;
  bool lifted_ = false;
};

inline hi::Area3D Box() { return {{0, {0.3, -0.2, 0.0}}, {0, {0.7, 0.2, 0.3}}}; }

inline hi::WorkCommand Command(hi::CommandId id) {
  hi::WorkCommand c;
  c.command_id = id;
  c.workpiece_type_id = 2;
  c.work_area = Box();
  c.discharge_pose = hi::WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  return c;
}

inline hi::WorkpieceRecognitionResultList Detections() {
  hi::WorkpieceRecognitionResultList list;
  list.workpieces.push_back({2, hi::SensorPose{0, {0.5, 0.0, 0.1}, {0, 0, 0, 1}},
                             hi::WorkpiecePose{0, {0, 0, 0.02}, {1, 0, 0, 0}}, 0.9});
  list.workpieces.push_back(
      {2, hi::SensorPose{std::nullopt, {0.6, 0.1, 0.1}, {0, 0, 0, 1}}, std::nullopt, std::nullopt});
  return list;
}

// Work detection whose answers the test scripts: a fixed list, optionally held until released or until the
// call's own timeout runs out (then kTimeout, as a real detector would).
class FakeWorkDetection final : public hi::WorkDetection {
 public:
  hi::CallResult<hi::WorkpieceRecognitionResultList> RecognizeWorkpieces(
      hi::WorkpieceTypeId type, const hi::Area3D& area, const hi::CallOptions& options) override {
    ++calls;
    last_area = area;
    last_timeout_s = options.timeout_s;
    if (type == 99)
      return hi::CallResult<hi::WorkpieceRecognitionResultList>::Error(hi::CallStatus::Code::kNotFound,
                                                                       "no model for workpiece type 99");
    std::unique_lock lock(mutex_);
    entered_ = true;
    entered_cv_.notify_all();
    if (hold) {
      const bool released =
          cv_.wait_for(lock, std::chrono::duration<double>(options.timeout_s), [&] { return released_; });
      if (!released) {
        return hi::CallResult<hi::WorkpieceRecognitionResultList>::Error(hi::CallStatus::Code::kTimeout,
                                                                         "detector took too long");
      }
    }
    return hi::CallResult<hi::WorkpieceRecognitionResultList>::Ok(Detections());
  }
  // Blocks until a call is inside RecognizeWorkpieces (bounded by 20 s).
  bool WaitEntered() {
    std::unique_lock lock(mutex_);
    return entered_cv_.wait_for(lock, std::chrono::seconds(20), [&] { return entered_; });
  }
  void Release() {
    std::lock_guard lock(mutex_);
    released_ = true;
    cv_.notify_all();
  }

  std::atomic<bool> hold{false};
  std::atomic<int> calls{0};
  hi::Area3D last_area;
  double last_timeout_s = 0;

 private:
  std::mutex mutex_;
  std::condition_variable cv_, entered_cv_;
  bool released_ = false;
  bool entered_ = false;
};

// A stream source the test drives: Publish() calls every subscriber synchronously.
template <class Result, class Callback>
class Publisher {
 public:
  hi::Subscription Add(Callback callback) {
    std::lock_guard lock(mutex_);
    const int id = next_++;
    callbacks_.emplace_back(id, std::move(callback));
    return hi::Subscription([this, id] {
      std::lock_guard l(mutex_);
      std::erase_if(callbacks_, [&](const auto& c) { return c.first == id; });
    });
  }
  void Publish(const Result& result, double stamp_s) {
    std::lock_guard lock(mutex_);
    for (auto& [id, callback] : callbacks_) callback(result, stamp_s);
  }
  size_t subscribers() const {
    std::lock_guard lock(mutex_);
    return callbacks_.size();
  }

 private:
  mutable std::mutex mutex_;
  int next_ = 0;
  std::vector<std::pair<int, Callback>> callbacks_;
};

class FakeSurrounding final : public hi::SurroundingMonitor {
 public:
  hi::CallResult<hi::SetResult> SetMonitoringAreas(const hi::AreaSettingList& areas,
                                                   const hi::CallOptions&) override {
    std::lock_guard lock(mutex);
    last_areas = areas;
    return hi::CallResult<hi::SetResult>::Ok(areas.settings.size() > 3 ? hi::SetResult::kFailed
                                                                       : hi::SetResult::kSucceeded);
  }
  hi::Subscription Subscribe(hi::SurroundingCallback callback) override {
    return stream.Add(std::move(callback));
  }

  std::mutex mutex;
  hi::AreaSettingList last_areas;
  Publisher<hi::SurroundingRecognitionResult, hi::SurroundingCallback> stream;
};

class FakeWs final : public hi::WsRecognition {
 public:
  hi::Subscription Subscribe(hi::WsCallback callback) override { return stream.Add(std::move(callback)); }
  Publisher<hi::WsRecognitionResult, hi::WsCallback> stream;
};

class FakeDischarge final : public hi::DischargeDetection {
 public:
  hi::CallResult<hi::DischargePositionResult> DetectDischargePosition(const hi::Area3D&,
                                                                      std::optional<hi::WorkpieceTypeId> type,
                                                                      const hi::CallOptions&) override {
    last_type = type;
    if (full)
      return hi::CallResult<hi::DischargePositionResult>::Error(hi::CallStatus::Code::kFailed,
                                                                "no free place in the tray");
    return hi::CallResult<hi::DischargePositionResult>::Ok(
        {hi::SensorPose{0, {0.1, 0.2, 0.0}, {0, 0, 0, 1}}, 0.8});
  }
  std::atomic<bool> full{false};
  std::optional<hi::WorkpieceTypeId> last_type;
};

}  // namespace hcm::transport::testing
