#include "render/brick_loader.hpp"

#include <algorithm>
#include <utility>

#include "render/brick_layout.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

BrickLoader::BrickLoader(int threads, std::size_t max_queued) : max_queued_(std::max<std::size_t>(1, max_queued)) {
  const int count = std::max(1, threads);
  workers_.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) workers_.emplace_back([this] { work(); });
}

BrickLoader::~BrickLoader() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    queue_.clear();
  }
  work_ready_.notify_all();
  for (auto& worker : workers_) worker.join();
}

bool BrickLoader::submit(BrickLoadRequest request, bool urgent, std::vector<BrickLoadRequest>* displaced) {
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= max_queued_) {
      if (!urgent) return false;
      if (displaced != nullptr) displaced->push_back(std::move(queue_.back()));
      queue_.pop_back();
    }
    if (urgent) {
      queue_.push_front(std::move(request));
    } else {
      queue_.push_back(std::move(request));
    }
  }
  work_ready_.notify_one();
  return true;
}

void BrickLoader::cancel_queued(std::vector<BrickLoadRequest>& out) {
  std::lock_guard lock(mutex_);
  for (auto& request : queue_) out.push_back(std::move(request));
  queue_.clear();
}

void BrickLoader::collect(std::vector<BrickLoadResult>& out) {
  std::lock_guard lock(mutex_);
  for (auto& result : done_) out.push_back(std::move(result));
  done_.clear();
}

void BrickLoader::wait(std::vector<BrickLoadResult>& out) {
  std::unique_lock lock(mutex_);
  done_ready_.wait(lock, [&] { return !done_.empty() || (queue_.empty() && running_ == 0); });
  for (auto& result : done_) out.push_back(std::move(result));
  done_.clear();
}

std::size_t BrickLoader::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

void BrickLoader::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    work_ready_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
    if (stopping_) return;
    BrickLoadRequest request = std::move(queue_.front());
    queue_.pop_front();
    ++running_;
    lock.unlock();

    BrickLoadResult result;
    result.ticket = request.ticket;
    result.bytes = request.bytes;
    if (auto volume = request.volume.lock()) {
      auto data = std::make_shared<std::vector<std::byte>>(request.bytes);
      result.status = volume->read_box(request.origin, request.size, *data);
      if (result.status) {
        if (volume->type() == core::DataType::kF32) {
          // The GPU sees non-finite values mapped, as for in-memory volumes.
          const float top = static_cast<float>(std::max(volume->max_value(), 0.0));
          float* values = reinterpret_cast<float*>(data->data());
          const std::size_t count = data->size() / sizeof(float);
          for (std::size_t i = 0; i < count; ++i) values[i] = finite_voxel(values[i], top);
        }
        const auto range = box_value_range(*data, volume->type());
        result.range[0] = range[0];
        result.range[1] = range[1];
        if (request.cell_size > 0) {
          result.cells = std::make_shared<const BrickCells>(
              exact_brick_cells(*volume, request.cell_size, request.origin, request.size, *data));
        }
        result.data = std::move(data);
      }
    } else {
      result.dropped = true;  // the volume closed while its request waited
    }

    lock.lock();
    --running_;
    done_.push_back(std::move(result));
    done_ready_.notify_all();
  }
}

}  // namespace fluocast::render
