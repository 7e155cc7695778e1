// The libusb-1.0 backend of UsbTransport. to_transfer_status() is the one place where libusb's error
// codes are interpreted; open() turns them into the error family through it. Hot-plug uses libusb's
// callback API with a small event thread, started only while a callback is registered.
#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/drivers/usb_transport.h"

namespace facestation::drivers {

std::string_view transfer_status_name(TransferStatus status) {
    switch (status) {
        case TransferStatus::kOk: return "ok";
        case TransferStatus::kTimeout: return "timeout";
        case TransferStatus::kStall: return "stall";
        case TransferStatus::kNoDevice: return "no device";
        case TransferStatus::kOverflow: return "overflow";
        case TransferStatus::kError: return "error";
    }
    return "error";
}

namespace {

// The one mapping of libusb error codes.
TransferStatus to_transfer_status(int code) {
    switch (code) {
        case LIBUSB_SUCCESS: return TransferStatus::kOk;
        case LIBUSB_ERROR_TIMEOUT: return TransferStatus::kTimeout;
        case LIBUSB_ERROR_PIPE: return TransferStatus::kStall;
        case LIBUSB_ERROR_NO_DEVICE:
        case LIBUSB_ERROR_NOT_FOUND: return TransferStatus::kNoDevice;
        case LIBUSB_ERROR_OVERFLOW: return TransferStatus::kOverflow;
        default: return TransferStatus::kError;
    }
}

TransferResult result_of(int code, int transferred) {
    return {to_transfer_status(code), static_cast<std::size_t>(std::max(0, transferred)),
            code == 0 ? std::string() : std::string(libusb_error_name(code))};
}

[[noreturn]] void throw_open_error(const std::string& what, int code) {
    const std::string message = what + " (" + libusb_error_name(code) + ")";
    if (code == LIBUSB_ERROR_BUSY) throw_error(ErrorCode::kBusy, message);
    if (code == LIBUSB_ERROR_ACCESS) throw_error(ErrorCode::kIo, message + ": permission denied (udev rule?)");
    switch (to_transfer_status(code)) {
        case TransferStatus::kNoDevice: throw_error(ErrorCode::kNotFound, message);
        case TransferStatus::kTimeout: throw_error(ErrorCode::kTimeout, message);
        default: throw_error(ErrorCode::kIo, message);
    }
}

std::string serial_of(libusb_device_handle* handle, const libusb_device_descriptor& d) {
    if (!d.iSerialNumber) return {};
    unsigned char buf[128] = {};
    const int n = libusb_get_string_descriptor_ascii(handle, d.iSerialNumber, buf, sizeof buf);
    return n > 0 ? std::string(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n)) : std::string();
}

class LibusbTransport final : public UsbTransport {
public:
    explicit LibusbTransport(const LibusbTransportOptions& options) : options_(options) {}
    ~LibusbTransport() override {
        set_hotplug_callback(nullptr);
        close();
        if (context_) libusb_exit(context_);
    }

    void open() override {
        close();
        ensure_context();
        libusb_device** list = nullptr;
        const auto n = libusb_get_device_list(context_, &list);
        if (n < 0) throw_open_error("scanner: cannot list USB devices to find " + device_id(), static_cast<int>(n));
        libusb_device_handle* found = nullptr;
        int last_error = LIBUSB_ERROR_NOT_FOUND;
        for (ssize_t i = 0; i < n && !found; ++i) {
            libusb_device_descriptor d{};
            if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
            if (d.idVendor != options_.vendor_id || d.idProduct != options_.product_id) continue;
            libusb_device_handle* h = nullptr;
            const int rc = libusb_open(list[i], &h);
            if (rc != 0) {
                last_error = rc;
                continue;
            }
            const std::string serial = serial_of(h, d);
            if (!options_.serial.empty() && serial != options_.serial) {
                libusb_close(h);
                continue;
            }
            found = h;
            info_ = {d.idVendor, d.idProduct, serial,
                     "bus " + std::to_string(libusb_get_bus_number(list[i])) + " port " +
                         std::to_string(libusb_get_port_number(list[i]))};
        }
        libusb_free_device_list(list, 1);
        if (!found) throw_open_error("scanner: no USB device " + device_id(), last_error);
        libusb_set_auto_detach_kernel_driver(found, 1);
        const int rc = libusb_claim_interface(found, options_.interface_number);
        if (rc != 0) {
            libusb_close(found);
            throw_open_error("scanner: cannot claim interface " + std::to_string(options_.interface_number), rc);
        }
        handle_ = found;
    }

    void close() override {
        if (!handle_) return;
        libusb_release_interface(handle_, options_.interface_number);
        libusb_close(handle_);
        handle_ = nullptr;
    }

    bool is_open() const override { return handle_ != nullptr; }

    TransferResult bulk_out(std::span<const std::uint8_t> data, int timeout_ms) override {
        if (!handle_) return {TransferStatus::kError, 0, "transport not open"};
        int done = 0;
        const int rc = libusb_bulk_transfer(handle_, options_.endpoint_out, const_cast<unsigned char*>(data.data()),
                                            static_cast<int>(data.size()), &done, static_cast<unsigned>(timeout_ms));
        return result_of(rc, done);
    }

    TransferResult bulk_in(std::span<std::uint8_t> buffer, int timeout_ms) override {
        if (!handle_) return {TransferStatus::kError, 0, "transport not open"};
        int done = 0;
        const int rc = libusb_bulk_transfer(handle_, options_.endpoint_in, buffer.data(), static_cast<int>(buffer.size()),
                                            &done, static_cast<unsigned>(timeout_ms));
        return result_of(rc, done);
    }

    TransferResult clear_halt(Endpoint endpoint) override {
        if (!handle_) return {TransferStatus::kError, 0, "transport not open"};
        return result_of(libusb_clear_halt(handle_, endpoint == Endpoint::kBulkIn ? options_.endpoint_in : options_.endpoint_out), 0);
    }

    TransferResult reset() override {
        if (!handle_) return {TransferStatus::kError, 0, "transport not open"};
        const int rc = libusb_reset_device(handle_);
        // NOT_FOUND here means the device re-enumerated: the handle is dead, open() again.
        if (rc == LIBUSB_ERROR_NOT_FOUND) close();
        return result_of(rc, 0);
    }

    void set_hotplug_callback(HotplugCallback callback) override {
        if (hotplug_registered_) {
            libusb_hotplug_deregister_callback(context_, hotplug_handle_);
            hotplug_registered_ = false;
            stop_events_ = true;
            if (events_.joinable()) events_.join();
        }
        {
            std::lock_guard lock(callback_mutex_);
            callback_ = std::move(callback);
        }
        if (!callback_) return;
        try {
            ensure_context();
        } catch (const Error&) {
            return;  // no USB subsystem: no device will ever arrive, so there is nothing to report
        }
        if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) return;  // then only polling open() finds devices
        const int rc = libusb_hotplug_register_callback(
            context_, static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
            LIBUSB_HOTPLUG_NO_FLAGS, options_.vendor_id, options_.product_id, LIBUSB_HOTPLUG_MATCH_ANY, &on_hotplug, this,
            &hotplug_handle_);
        if (rc != 0) return;
        hotplug_registered_ = true;
        stop_events_ = false;
        events_ = std::thread([this] {
            while (!stop_events_) {
                timeval tv{0, 100000};
                libusb_handle_events_timeout_completed(context_, &tv, nullptr);
            }
        });
    }

    UsbDeviceInfo info() const override { return info_; }

private:
    static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device* device, libusb_hotplug_event event, void* self) {
        auto* t = static_cast<LibusbTransport*>(self);
        libusb_device_descriptor d{};
        libusb_get_device_descriptor(device, &d);
        UsbDeviceInfo info{d.idVendor, d.idProduct, {},
                           "bus " + std::to_string(libusb_get_bus_number(device)) + " port " +
                               std::to_string(libusb_get_port_number(device))};
        std::lock_guard lock(t->callback_mutex_);
        try {
            if (t->callback_)
                t->callback_(event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED ? HotplugEvent::kArrived : HotplugEvent::kLeft, info);
        } catch (...) {
            // An exception must not unwind through libusb's C frames; the contract says callbacks
            // do not throw, so this only keeps a broken one from taking the process down.
        }
        return 0;
    }

    std::string device_id() const {
        char id[16];
        std::snprintf(id, sizeof id, "%04x:%04x", options_.vendor_id, options_.product_id);
        return id;
    }

    void ensure_context() {
        if (context_) return;
        const int rc = libusb_init(&context_);
        if (rc != 0) {
            context_ = nullptr;
            // No USB subsystem (a container without /dev/bus/usb): then no scanner can be attached.
            throw_error(ErrorCode::kNotFound, "scanner: no USB device " + device_id() + " (libusb cannot start: " +
                                                  libusb_error_name(rc) + ")");
        }
    }

    LibusbTransportOptions options_;
    libusb_context* context_ = nullptr;
    libusb_device_handle* handle_ = nullptr;
    UsbDeviceInfo info_;
    std::mutex callback_mutex_;  // guards callback_ (called on the event thread)
    HotplugCallback callback_;
    libusb_hotplug_callback_handle hotplug_handle_{};
    bool hotplug_registered_ = false;
    std::atomic<bool> stop_events_{false};
    std::thread events_;
};

}  // namespace

std::unique_ptr<UsbTransport> make_libusb_transport(const LibusbTransportOptions& options) {
    return std::make_unique<LibusbTransport>(options);
}

std::vector<UsbDeviceInfo> list_libusb_devices(std::uint16_t vendor_id, std::uint16_t product_id) {
    std::vector<UsbDeviceInfo> out;
    libusb_context* context = nullptr;
    if (libusb_init(&context) != 0) return out;
    libusb_device** list = nullptr;
    const auto n = libusb_get_device_list(context, &list);
    for (ssize_t i = 0; i < n; ++i) {
        libusb_device_descriptor d{};
        if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
        if (d.idVendor != vendor_id || d.idProduct != product_id) continue;
        out.push_back({d.idVendor, d.idProduct, {},
                       "bus " + std::to_string(libusb_get_bus_number(list[i])) + " port " +
                           std::to_string(libusb_get_port_number(list[i]))});
    }
    if (n >= 0) libusb_free_device_list(list, 1);
    libusb_exit(context);
    return out;
}

}  // namespace facestation::drivers
