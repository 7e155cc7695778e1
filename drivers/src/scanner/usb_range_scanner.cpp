// Host protocol driver (see usb_range_scanner.h for the recovery rules). TransferStatus becomes a
// facestation::Error only here, in fail(), so every message names the scanner, the request and the
// attempts.
#include "facestation/drivers/usb_range_scanner.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/drivers/scanner_protocol.h"

namespace facestation::drivers {

namespace {

using protocol::Opcode;
using protocol::Status;
using Clock = std::chrono::steady_clock;

class UsbRangeScanner final : public RangeScanner {
public:
    UsbRangeScanner(std::unique_ptr<UsbTransport> transport, const UsbScannerOptions& options)
        : transport_(std::move(transport)), options_(options), in_buffer_(protocol::kMaxPacket) {}

    ~UsbRangeScanner() override {
        if (transport_) transport_->close();
    }

    ScannerIdentity identify() override {
        std::lock_guard lock(io_mutex_);
        ensure_session();
        return identity_;
    }

    ScannerConfig configuration() override {
        std::lock_guard lock(io_mutex_);
        ensure_session();
        const auto reply = expect_ok(Opcode::kGetConfig, {});
        const auto config = protocol::decode_config(reply.payload);
        if (!config) throw_error(ErrorCode::kProtocol, "scanner: malformed GET_CONFIG answer");
        return *config;
    }

    void configure(const ScannerConfig& config) override {
        if (config.laser_power < 0 || config.laser_power > 255)
            throw_error(ErrorCode::kInvalidArgument, "scanner: laser power " + std::to_string(config.laser_power) + " outside 0-255");
        if (config.focus_distance_mm < 500 || config.focus_distance_mm > 2500)
            throw_error(ErrorCode::kInvalidArgument,
                        "scanner: focus distance " + std::to_string(config.focus_distance_mm) + " mm outside 500-2500 mm");
        std::lock_guard lock(io_mutex_);
        ensure_session();
        expect_ok(Opcode::kSetConfig, protocol::encode_config(config));
    }

    void start_scan() override {
        std::lock_guard lock(io_mutex_);
        abort_requested_ = false;
        ensure_session();
        expect_ok(Opcode::kStartScan, {});
        transfer_fraction_ = 0.0;
    }

    ScanProgress progress() override {
        std::lock_guard lock(io_mutex_);
        ensure_session();
        const auto s = get_status();
        return {s.state, s.sweep_permille / 1000.0, transfer_fraction_.load()};
    }

    ScanImages fetch() override {
        std::lock_guard lock(io_mutex_);
        ensure_session();
        const auto sweep_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                       std::chrono::duration<double>(options_.sweep_timeout_s));
        for (;;) {
            check_abort();
            const auto s = get_status();
            if (s.state == ScannerState::kReady) break;
            if (s.state != ScannerState::kScanning)
                throw_error(ErrorCode::kDevice, "scanner: no scan to fetch (state " + std::string(state_name(s.state)) + ")");
            if (Clock::now() > sweep_deadline)
                throw_error(ErrorCode::kTimeout, "scanner: sweep not finished within " + std::to_string(options_.sweep_timeout_s) + " s");
            std::this_thread::sleep_for(std::chrono::milliseconds(options_.poll_interval_ms));
        }
        const auto info_packet = expect_ok(Opcode::kGetScanInfo, {});
        const auto info = protocol::decode_scan_info(info_packet.payload);
        if (!info) throw_error(ErrorCode::kProtocol, "scanner: malformed GET_SCAN_INFO answer");
        // The blob is a local: whatever goes wrong below, nothing of it escapes (no partial scans).
        std::vector<std::uint8_t> blob(info->total_bytes);
        for (std::uint32_t index = 0; index < info->chunk_count; ++index) {
            check_abort();
            const std::size_t begin = static_cast<std::size_t>(index) * info->chunk_size;
            const std::size_t size = std::min<std::size_t>(info->chunk_size, info->total_bytes - begin);
            for (int attempt = 0;; ++attempt) {
                const auto reply = expect_ok(Opcode::kReadChunk, protocol::encode_chunk_request(info->scan_id, index));
                const auto chunk = protocol::decode_chunk(reply.payload);
                if (chunk && chunk->scan_id == info->scan_id && chunk->index == index && chunk->data.size() == size &&
                    protocol::crc32(chunk->data) == chunk->data_crc) {
                    std::copy(chunk->data.begin(), chunk->data.end(), blob.begin() + static_cast<std::ptrdiff_t>(begin));
                    break;
                }
                bump(stats_.corrupt_packets);
                if (attempt >= options_.retries)
                    throw_error(ErrorCode::kProtocol, "scanner: chunk " + std::to_string(index) + " of scan " +
                                                          std::to_string(info->scan_id) + " failed its check " +
                                                          std::to_string(attempt + 1) + " times");
                bump(stats_.chunk_resumes);
            }
            transfer_fraction_ = static_cast<double>(index + 1) / info->chunk_count;
        }
        auto images = protocol::unpack_scan(*info, blob);
        if (!images) throw_error(ErrorCode::kProtocol, "scanner: scan data does not match its description");
        add(stats_.payload_bytes, images->payload_bytes());
        return std::move(*images);
    }

    void abort() override {
        abort_requested_ = true;
        std::unique_lock lock(io_mutex_, std::try_to_lock);
        if (!lock.owns_lock()) return;  // fetch() in progress: it sees the flag and sends ABORT itself
        abort_requested_ = false;
        ensure_session();
        expect_ok(Opcode::kAbort, {});
    }

    ScannerStatus status() override {
        std::lock_guard lock(io_mutex_);
        ScannerStatus st;
        try {
            ensure_session();
            const auto s = get_status();
            st = {true, s.state, s.boot_id};
        } catch (const Error& e) {
            if (e.code() != ErrorCode::kNotFound && e.code() != ErrorCode::kDisconnected) throw;
        }
        return st;
    }

    TransferStats stats() const override {
        std::lock_guard lock(stats_mutex_);
        return stats_;
    }

private:
    static std::string_view state_name(ScannerState s) {
        switch (s) {
            case ScannerState::kIdle: return "idle";
            case ScannerState::kScanning: return "scanning";
            case ScannerState::kReady: return "ready";
            case ScannerState::kAborted: return "aborted";
        }
        return "?";
    }

    void check_abort() {
        if (!abort_requested_.exchange(false)) return;
        try {
            expect_ok(Opcode::kAbort, {});
        } catch (const Error&) {
            // The caller asked to stop; a scanner that cannot hear it is reported by the next call.
            needs_session_ = true;
        }
        throw_error(ErrorCode::kCancelled, "scanner: scan aborted");
    }

    protocol::StatusReply get_status() {
        const auto reply = expect_ok(Opcode::kGetStatus, {});
        const auto s = protocol::decode_status_reply(reply.payload);
        if (!s) throw_error(ErrorCode::kProtocol, "scanner: malformed GET_STATUS answer");
        if (s->boot_id != boot_id_) {
            needs_session_ = true;
            throw_error(ErrorCode::kDevice, "scanner: restarted (boot " + std::to_string(s->boot_id) + ")");
        }
        return *s;
    }

    // Opens the transport and says HELLO if this is the first call, or after an unplug, a restart or
    // a request that never got its answer (stale bytes may still be in flight).
    void ensure_session() {
        if (transport_->is_open() && !needs_session_) {
            if (std::chrono::duration<double>(Clock::now() - last_answer_).count() < options_.keepalive_probe_s) return;
            const auto reply = transact(Opcode::kKeepAlive, {});
            if (reply.status == Status::kOk) return;
            if (reply.status != Status::kSessionLost) fail_status(Opcode::kKeepAlive, reply.status);
            needs_session_ = true;  // restarted while idle: say HELLO again below
        }
        if (opened_once_) bump(stats_.reopens);
        // A device that stopped answering gets a port reset first (firmware hangs are what it cures).
        if (needs_reset_ && transport_->is_open()) transport_->reset();
        needs_reset_ = false;
        transport_->open();
        opened_once_ = true;
        needs_session_ = true;
        // Drain whatever the device still had queued for an earlier session.
        while (transport_->bulk_in(in_buffer_, 1).status == TransferStatus::kOk) {
        }
        const auto reply = transact(Opcode::kHello, {});
        if (reply.status != Status::kOk) fail_status(Opcode::kHello, reply.status);
        const auto hello = protocol::decode_hello_reply(reply.payload);
        if (!hello) throw_error(ErrorCode::kProtocol, "scanner: malformed HELLO answer");
        identity_ = hello->identity;
        boot_id_ = hello->boot_id;
        needs_session_ = false;
    }

    protocol::Packet expect_ok(Opcode op, const std::vector<std::uint8_t>& payload) {
        auto reply = transact(op, payload);
        if (reply.status != Status::kOk) fail_status(op, reply.status);
        return reply;
    }

    [[noreturn]] void fail_status(Opcode op, Status status) {
        const std::string what = "scanner: " + std::string(protocol::opcode_name(static_cast<std::uint8_t>(op))) +
                                 " answered '" + std::string(protocol::status_name(status)) + "'";
        switch (status) {
            case Status::kSessionLost:
                needs_session_ = true;
                throw_error(ErrorCode::kDevice, what + ": the scanner restarted; any scan in progress is lost");
            case Status::kBusy: throw_error(ErrorCode::kBusy, what);
            case Status::kBadConfig: throw_error(ErrorCode::kInvalidArgument, what);
            case Status::kNoScan: throw_error(ErrorCode::kDevice, what + ": the scan is gone");
            case Status::kDeviceFault: throw_error(ErrorCode::kDevice, what);
            default: throw_error(ErrorCode::kProtocol, what);
        }
    }

    // Turns a transfer outcome that retries did not cure into the error family.
    [[noreturn]] void fail(Opcode op, const TransferResult& r, int attempts) {
        const std::string what = "scanner: " + std::string(protocol::opcode_name(static_cast<std::uint8_t>(op)));
        const std::string tries = " (" + std::to_string(attempts) + " attempt" + (attempts == 1 ? "" : "s") + ")";
        switch (r.status) {
            case TransferStatus::kNoDevice:
                needs_session_ = true;
                transport_->close();
                throw_error(ErrorCode::kDisconnected, what + ": device disconnected (" + r.detail + ")");
            case TransferStatus::kTimeout:
                needs_session_ = true;
                needs_reset_ = true;
                throw_error(ErrorCode::kTimeout, what + ": no answer within " + std::to_string(options_.transfer_timeout_ms) +
                                                     " ms" + tries);
            case TransferStatus::kStall:
                needs_session_ = true;
                throw_error(ErrorCode::kDevice, what + ": endpoint stalled" + tries + " (" + r.detail + ")");
            case TransferStatus::kOverflow:
            case TransferStatus::kOk:
                needs_session_ = true;
                throw_error(ErrorCode::kProtocol, what + ": corrupt or unexpected answers" + tries);
            case TransferStatus::kError: break;
        }
        needs_session_ = true;
        throw_error(ErrorCode::kIo, what + ": USB I/O error (" + r.detail + ")");
    }

    // One request, answered: retries on timeout, stall and corruption; drops stale answers.
    protocol::Packet transact(Opcode op, const std::vector<std::uint8_t>& payload) {
        TransferResult last;
        const int attempts = options_.retries + 1;
        for (int attempt = 0; attempt < attempts; ++attempt) {
            if (attempt > 0) bump(stats_.retries);
            const std::uint32_t seq = ++sequence_;
            protocol::encode_packet(static_cast<std::uint8_t>(op), seq, Status::kOk, payload, out_buffer_);
            auto out = transport_->bulk_out(out_buffer_, options_.transfer_timeout_ms);
            if (out.status == TransferStatus::kOk) {
                bump(stats_.packets_sent);
                add(stats_.bus_bytes, out.bytes);
            } else {
                last = out;
                if (out.status == TransferStatus::kNoDevice || out.status == TransferStatus::kError) fail(op, out, attempt + 1);
                if (out.status == TransferStatus::kStall) {
                    transport_->clear_halt(Endpoint::kBulkOut);
                    bump(stats_.stalls_cleared);
                }
                continue;
            }
            const auto deadline = Clock::now() + std::chrono::milliseconds(options_.transfer_timeout_ms);
            for (;;) {
                const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
                if (left <= 0) {
                    last = {TransferStatus::kTimeout, 0, "no answer"};
                    break;
                }
                auto in = transport_->bulk_in(in_buffer_, static_cast<int>(left));
                if (in.status == TransferStatus::kNoDevice || in.status == TransferStatus::kError) fail(op, in, attempt + 1);
                if (in.status == TransferStatus::kStall) {
                    transport_->clear_halt(Endpoint::kBulkIn);
                    bump(stats_.stalls_cleared);
                    last = in;
                    break;
                }
                if (in.status != TransferStatus::kOk) {
                    last = in;
                    break;
                }
                add(stats_.bus_bytes, in.bytes);
                bump(stats_.packets_received);
                auto decoded = protocol::decode_packet(std::span<const std::uint8_t>(in_buffer_.data(), in.bytes));
                if (!decoded.packet) {
                    // A corrupt answer is most likely ours: ask again rather than wait for the timeout.
                    bump(stats_.corrupt_packets);
                    last = {TransferStatus::kOk, in.bytes, std::string(protocol::decode_error_name(decoded.error))};
                    break;
                }
                auto& p = *decoded.packet;
                if (p.sequence != seq || p.opcode != (static_cast<std::uint8_t>(op) | protocol::kResponseBit)) {
                    bump(stats_.stale_packets);
                    continue;
                }
                if (p.status == Status::kBadCrc) {  // the device got a corrupt request
                    last = {TransferStatus::kOk, 0, "device reports a corrupt request"};
                    break;
                }
                last_answer_ = Clock::now();
                return std::move(p);
            }
        }
        fail(op, last, attempts);
    }

    void bump(std::uint64_t& counter) { add(counter, 1); }
    void add(std::uint64_t& counter, std::uint64_t n) {
        std::lock_guard lock(stats_mutex_);
        counter += n;
    }

    std::unique_ptr<UsbTransport> transport_;
    UsbScannerOptions options_;
    std::mutex io_mutex_;             // one request at a time on the transport; guards the members below
    std::uint32_t sequence_ = 0;
    bool needs_session_ = true;
    bool needs_reset_ = false;
    bool opened_once_ = false;
    std::uint32_t boot_id_ = 0;
    Clock::time_point last_answer_{};
    ScannerIdentity identity_;
    std::vector<std::uint8_t> out_buffer_;
    std::vector<std::uint8_t> in_buffer_;
    std::atomic<bool> abort_requested_{false};
    std::atomic<double> transfer_fraction_{0.0};
    mutable std::mutex stats_mutex_;  // guards stats_ (read from other threads by stats())
    TransferStats stats_;
};

}  // namespace

std::unique_ptr<RangeScanner> make_usb_range_scanner(std::unique_ptr<UsbTransport> transport,
                                                     const UsbScannerOptions& options) {
    return std::make_unique<UsbRangeScanner>(std::move(transport), options);
}

}  // namespace facestation::drivers
