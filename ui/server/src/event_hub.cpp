// EventHub (event_hub.h).
#include "facestation/server/event_hub.h"

namespace facestation::server {

std::int64_t wall_clock_us() {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::uint64_t EventHub::publish(nlohmann::json event, std::int64_t subject, bool kiosk_visible) {
    std::lock_guard lock(mutex_);
    const std::uint64_t seq = next_++;
    event["seq"] = seq;
    event["ts_us"] = wall_clock_us();
    ring_.push_back({seq, subject, kiosk_visible, event.dump()});
    while (ring_.size() > capacity_) ring_.pop_front();
    cv_.notify_all();
    return seq;
}

std::vector<HubEvent> EventHub::since(std::uint64_t after, std::chrono::milliseconds wait, bool& gap) {
    std::unique_lock lock(mutex_);
    const std::uint64_t wakes = wakes_;
    cv_.wait_for(lock, wait, [&] { return closed_ || next_ - 1 > after || wakes_ != wakes; });
    gap = !ring_.empty() && ring_.front().seq > after + 1;
    std::vector<HubEvent> out;
    for (const auto& e : ring_)
        if (e.seq > after) out.push_back(e);
    return out;
}

std::uint64_t EventHub::last_seq() const {
    std::lock_guard lock(mutex_);
    return next_ - 1;
}

void EventHub::wake_readers() {
    std::lock_guard lock(mutex_);
    ++wakes_;
    cv_.notify_all();
}

void EventHub::close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    cv_.notify_all();
}

bool EventHub::closed() const {
    std::lock_guard lock(mutex_);
    return closed_;
}

}  // namespace facestation::server
