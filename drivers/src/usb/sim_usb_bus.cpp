// The simulated USB bus: an IN queue with arrival times (the link's rate, scaled), plug state with a
// generation number (a handle opened before an unplug stays dead, as with libusb), and the fault
// script applied to the device's answers.
#include "facestation/drivers/sim_usb_bus.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/drivers/scanner_protocol.h"

namespace facestation::drivers {

using Clock = std::chrono::steady_clock;

std::string_view bus_fault_name(BusFault fault) {
    switch (fault) {
        case BusFault::kUnplug: return "unplug";
        case BusFault::kStall: return "stall";
        case BusFault::kTimeout: return "timeout";
        case BusFault::kDrop: return "drop";
        case BusFault::kDuplicate: return "duplicate";
        case BusFault::kCorrupt: return "corrupt";
        case BusFault::kReset: return "reset";
    }
    return "unknown";
}

std::optional<BusFault> parse_bus_fault(std::string_view name) {
    for (auto f : {BusFault::kUnplug, BusFault::kStall, BusFault::kTimeout, BusFault::kDrop, BusFault::kDuplicate,
                   BusFault::kCorrupt, BusFault::kReset})
        if (bus_fault_name(f) == name) return f;
    return std::nullopt;
}

struct SimUsbBus::Impl {
    struct InTransfer {
        std::vector<std::uint8_t> bytes;
        Clock::time_point ready_at;
    };
    struct Armed {
        FaultSpec spec;
        int seen = 0;   // data packets seen since arming
        int hits = 0;
    };
    struct Listener {
        std::uint64_t token;
        HotplugCallback callback;
    };

    std::mutex mutex;                  // guards everything below
    std::condition_variable changed;   // IN data arrived, plug state changed
    std::shared_ptr<SimUsbDevice> device;
    bool plugged = false;
    std::uint64_t generation = 0;      // bumped at every plug-in
    std::optional<Clock::time_point> replug_at;
    std::deque<InTransfer> in_queue;
    Clock::time_point link_free_at{};
    bool in_halted = false;
    std::optional<Clock::time_point> silent_until;
    std::vector<Armed> faults;
    std::vector<Listener> listeners;
    bool pending_left = false;         // an unplug fault fired inside a device call: announce it
    std::uint64_t next_token = 1;
    BusCounters counters;
};

namespace {
Clock::duration scaled(double device_seconds, double time_scale) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(device_seconds * time_scale));
}
}  // namespace

SimUsbBus::SimUsbBus(const SimUsbBusOptions& options) : options_(options), impl_(std::make_unique<Impl>()) {}
SimUsbBus::~SimUsbBus() = default;

std::shared_ptr<SimUsbBus> SimUsbBus::create(const SimUsbBusOptions& options) {
    return std::make_shared<SimUsbBus>(options);
}

namespace {
void notify(std::vector<HotplugCallback> callbacks, HotplugEvent event, const UsbDeviceInfo& info) {
    for (auto& c : callbacks) c(event, info);
}
}  // namespace

// The host-side handle. Holds the generation it opened, so that a replug invalidates it.
class SimUsbTransport final : public UsbTransport {
public:
    explicit SimUsbTransport(std::shared_ptr<SimUsbBus> bus) : bus_(std::move(bus)) {}
    ~SimUsbTransport() override {
        set_hotplug_callback(nullptr);
        close();
    }

    void open() override {
        auto& s = *bus_->impl_;
        std::unique_lock lock(s.mutex);
        bus_->apply_replug(lock);
        if (!s.plugged || !s.device) throw_error(ErrorCode::kNotFound, "scanner: no device on the simulated USB bus");
        generation_ = s.generation;
        open_ = true;
        info_ = s.device->info();
    }
    void close() override { open_ = false; }
    bool is_open() const override { return open_; }

    TransferResult bulk_out(std::span<const std::uint8_t> data, int timeout_ms) override {
        auto& s = *bus_->impl_;
        std::unique_lock lock(s.mutex);
        if (auto r = check(lock)) return *r;
        if (s.silent_until && Clock::now() < *s.silent_until) {
            // A hung device NAKs: the host's OUT transfer times out.
            lock.unlock();
            std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
            return {TransferStatus::kTimeout, 0, "device not responding (simulated)"};
        }
        s.counters.bytes_out += data.size();
        auto send = [this, &s](std::vector<std::uint8_t> bytes) { bus_->device_send(s, std::move(bytes)); };
        s.device->on_bulk_out(data, send);
        s.changed.notify_all();
        if (s.pending_left) {
            s.pending_left = false;
            std::vector<HotplugCallback> callbacks;
            for (auto& l : s.listeners) callbacks.push_back(l.callback);
            const auto info = s.device->info();
            lock.unlock();
            notify(std::move(callbacks), HotplugEvent::kLeft, info);
        }
        return {TransferStatus::kOk, data.size(), {}};
    }

    TransferResult bulk_in(std::span<std::uint8_t> buffer, int timeout_ms) override {
        auto& s = *bus_->impl_;
        const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
        std::unique_lock lock(s.mutex);
        for (;;) {
            if (auto r = check(lock)) return *r;
            if (s.in_halted) return {TransferStatus::kStall, 0, "bulk IN endpoint halted (simulated)"};
            const auto now = Clock::now();
            if (!s.in_queue.empty() && s.in_queue.front().ready_at <= now) {
                auto transfer = std::move(s.in_queue.front());
                s.in_queue.pop_front();
                if (transfer.bytes.size() > buffer.size()) return {TransferStatus::kOverflow, 0, "babble (simulated)"};
                std::copy(transfer.bytes.begin(), transfer.bytes.end(), buffer.begin());
                s.counters.bytes_in += transfer.bytes.size();
                return {TransferStatus::kOk, transfer.bytes.size(), {}};
            }
            if (now >= deadline) return {TransferStatus::kTimeout, 0, "no IN data within the timeout (simulated)"};
            auto wake = deadline;
            if (!s.in_queue.empty()) wake = std::min(wake, s.in_queue.front().ready_at);
            if (s.replug_at) wake = std::min(wake, *s.replug_at);
            s.changed.wait_until(lock, wake);
        }
    }

    TransferResult clear_halt(Endpoint endpoint) override {
        auto& s = *bus_->impl_;
        std::unique_lock lock(s.mutex);
        if (auto r = check(lock)) return *r;
        if (endpoint == Endpoint::kBulkIn) s.in_halted = false;
        return {};
    }

    TransferResult reset() override {
        auto& s = *bus_->impl_;
        std::unique_lock lock(s.mutex);
        if (auto r = check(lock)) return *r;
        s.in_queue.clear();
        s.in_halted = false;
        s.silent_until.reset();
        s.device->on_reset();
        return {};
    }

    void set_hotplug_callback(HotplugCallback callback) override {
        auto& s = *bus_->impl_;
        std::lock_guard lock(s.mutex);
        std::erase_if(s.listeners, [&](const auto& l) { return l.token == token_; });
        token_ = 0;
        if (callback) {
            token_ = s.next_token++;
            s.listeners.push_back({token_, std::move(callback)});
        }
    }

    UsbDeviceInfo info() const override { return info_; }

private:
    std::optional<TransferResult> check(std::unique_lock<std::mutex>& lock) {
        auto& s = *bus_->impl_;
        bus_->apply_replug(lock);
        if (!open_) return TransferResult{TransferStatus::kError, 0, "transport not open"};
        if (!s.plugged || s.generation != generation_)
            return TransferResult{TransferStatus::kNoDevice, 0, "LIBUSB_ERROR_NO_DEVICE (simulated)"};
        return std::nullopt;
    }

    std::shared_ptr<SimUsbBus> bus_;
    std::uint64_t generation_ = 0;
    bool open_ = false;
    std::uint64_t token_ = 0;
    UsbDeviceInfo info_;
};

std::unique_ptr<UsbTransport> SimUsbBus::make_transport() { return std::make_unique<SimUsbTransport>(shared_from_this()); }

void SimUsbBus::attach(std::shared_ptr<SimUsbDevice> device) {
    std::unique_lock lock(impl_->mutex);
    impl_->device = std::move(device);
    plug_locked(lock);
}

void SimUsbBus::plug() {
    std::unique_lock lock(impl_->mutex);
    if (!impl_->device || impl_->plugged) return;
    plug_locked(lock);
}

void SimUsbBus::plug_locked(std::unique_lock<std::mutex>& lock) {
    auto& s = *impl_;
    s.plugged = true;
    ++s.generation;
    ++s.counters.plug_events;
    s.replug_at.reset();
    s.in_queue.clear();
    s.in_halted = false;
    s.silent_until.reset();
    s.device->on_reset();
    const auto info = s.device->info();
    std::vector<HotplugCallback> callbacks;
    for (auto& l : s.listeners) callbacks.push_back(l.callback);
    s.changed.notify_all();
    lock.unlock();
    notify(std::move(callbacks), HotplugEvent::kArrived, info);
    lock.lock();
}

void SimUsbBus::unplug() {
    std::unique_lock lock(impl_->mutex);
    unplug_locked(lock);
}

void SimUsbBus::unplug_locked(std::unique_lock<std::mutex>& lock) {
    auto& s = *impl_;
    if (!s.plugged) return;
    s.plugged = false;
    s.in_queue.clear();
    const auto info = s.device ? s.device->info() : UsbDeviceInfo{};
    std::vector<HotplugCallback> callbacks;
    for (auto& l : s.listeners) callbacks.push_back(l.callback);
    s.changed.notify_all();
    lock.unlock();
    notify(std::move(callbacks), HotplugEvent::kLeft, info);
    lock.lock();
}

void SimUsbBus::apply_replug(std::unique_lock<std::mutex>& lock) {
    auto& s = *impl_;
    if (s.replug_at && Clock::now() >= *s.replug_at && !s.plugged && s.device) plug_locked(lock);
}

bool SimUsbBus::plugged() {
    std::unique_lock lock(impl_->mutex);
    apply_replug(lock);
    return impl_->plugged;
}

void SimUsbBus::inject(const FaultSpec& fault) {
    std::lock_guard lock(impl_->mutex);
    impl_->faults.push_back({fault});
}

void SimUsbBus::clear_faults() {
    std::lock_guard lock(impl_->mutex);
    impl_->faults.clear();
    impl_->in_halted = false;
    impl_->silent_until.reset();
}

BusCounters SimUsbBus::counters() {
    std::lock_guard lock(impl_->mutex);
    return impl_->counters;
}

// Called by the device (bus mutex held) for each answer: queue it at the link's pace, unless a fault
// takes it.
void SimUsbBus::device_send(Impl& s, std::vector<std::uint8_t> bytes) {
    const auto now = Clock::now();
    if (s.silent_until && now < *s.silent_until) return;
    const auto header = protocol::peek_header(bytes);
    const bool data_packet =
        header && header->opcode == (static_cast<std::uint8_t>(protocol::Opcode::kReadChunk) | protocol::kResponseBit) &&
        header->payload_length > protocol::kChunkHeaderSize;
    int copies = 1;
    if (data_packet) {
        for (auto& f : s.faults) {
            if (f.hits >= f.spec.count) continue;
            if (f.seen++ < f.spec.after_data_packets) continue;
            ++f.hits;
            ++s.counters.faults_fired;
            switch (f.spec.kind) {
                case BusFault::kDrop: copies = 0; break;
                case BusFault::kDuplicate: copies = 2; break;
                case BusFault::kCorrupt: bytes[bytes.size() / 2] ^= 0x5A; break;
                case BusFault::kStall:
                    s.in_halted = true;
                    copies = 0;
                    break;
                case BusFault::kTimeout:
                    s.silent_until = now + scaled(f.spec.duration_s, options_.time_scale);
                    copies = 0;
                    break;
                case BusFault::kReset:
                    s.device->on_reset();
                    copies = 0;
                    break;
                case BusFault::kUnplug: {
                    if (f.spec.duration_s > 0) s.replug_at = now + scaled(f.spec.duration_s, options_.time_scale);
                    // Listeners are told once the bus mutex is released (after this OUT transfer).
                    s.plugged = false;
                    s.in_queue.clear();
                    s.pending_left = true;
                    copies = 0;
                    break;
                }
            }
            break;  // one fault per packet
        }
    }
    for (int c = 0; c < copies; ++c) {
        const auto start = std::max(now, s.link_free_at);
        const auto ready = start + scaled(static_cast<double>(bytes.size()) / options_.bytes_per_second, options_.time_scale);
        s.link_free_at = ready;
        s.in_queue.push_back({bytes, ready});
    }
}

}  // namespace facestation::drivers
