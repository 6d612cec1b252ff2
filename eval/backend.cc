#include "eval/backend.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>

#include "absl/status/status.h"

namespace floc::eval {
namespace {

class InProcessSession final : public BackendSessionInterface {
 public:
  explicit InProcessSession(std::unique_ptr<core::Localizer> localizer)
      : localizer_(std::move(localizer)) {}

  absl::Status Reset() override {
    localizer_->Reset();
    return absl::OkStatus();
  }

  absl::StatusOr<StepOutput> Step(const std::optional<core::Pose2>& relative_motion,
                                  const core::Rays& rays) override {
    absl::StatusOr<core::LocalizationResult> r = localizer_->Step(relative_motion, rays);
    if (!r.ok()) return r.status();
    StepOutput out;
    out.estimate = std::move(r->estimate);
    out.timings = r->timings;
    return out;
  }

  cv::Mat PosteriorImage() const override {
    const core::HistogramFilter& f = localizer_->filter();
    std::vector<float> heat = f.CellMaxima();
    cv::Mat img(f.height(), f.width(), CV_32F, heat.data());
    img = img.clone();  // own the pixels
    return img;
  }

  double posterior_cell_size() const override { return localizer_->table().cell_size(); }

 private:
  std::unique_ptr<core::Localizer> localizer_;
};

}  // namespace

InProcessBackend::InProcessBackend(const core::LocalizerOptions& localizer,
                                   const core::RayTableOptions& table, core::ThreadPool* pool,
                                   std::string table_cache_dir)
    : localizer_(localizer),
      table_options_(table),
      pool_(pool),
      cache_dir_(std::move(table_cache_dir)) {}

absl::StatusOr<FloorplanAssets> InProcessBackend::Assets(const core::Floorplan& floorplan) {
  absl::MutexLock lock(&mu_);
  auto it = assets_.find(floorplan.content_hash());
  if (it != assets_.end()) return it->second;
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<core::RayTable> table =
      cache_dir_.empty()
          ? core::RayTable::Build(floorplan, table_options_, pool_)
          : core::RayTable::LoadOrBuild(floorplan, table_options_, cache_dir_, pool_);
  if (!table.ok()) return table.status();
  if (localizer_.likelihood.pass_through_penalty_m > 0) {
    // Matching that lets rays pass a plan wall reads the table's layer.
    if (absl::Status s = table->BuildPassThrough(floorplan, core::PlanTolerantPreset::kPassWallM,
                                                 cache_dir_, pool_);
        !s.ok()) {
      return s;
    }
  }
  absl::StatusOr<core::RayCaster> caster = core::RayCaster::Create(floorplan);
  if (!caster.ok()) return caster.status();
  table_build_ms_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  FloorplanAssets assets{std::make_shared<const core::RayTable>(std::move(*table)),
                         std::make_shared<const core::RayCaster>(std::move(*caster))};
  assets_.emplace(floorplan.content_hash(), assets);
  return assets;
}

double InProcessBackend::table_build_ms() const {
  absl::MutexLock lock(&mu_);
  return table_build_ms_;
}

absl::StatusOr<std::unique_ptr<BackendSessionInterface>> InProcessBackend::CreateSession(
    std::shared_ptr<const core::Floorplan> floorplan) {
  if (floorplan == nullptr) return absl::InvalidArgumentError("null floorplan");
  absl::StatusOr<FloorplanAssets> assets = Assets(*floorplan);
  if (!assets.ok()) return assets.status();
  absl::StatusOr<std::unique_ptr<core::Localizer>> localizer = core::Localizer::Create(
      std::move(floorplan), assets->table, localizer_, pool_, assets->caster);
  if (!localizer.ok()) return localizer.status();
  return std::unique_ptr<BackendSessionInterface>(new InProcessSession(std::move(*localizer)));
}

}  // namespace floc::eval
