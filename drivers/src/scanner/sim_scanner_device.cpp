// The simulated scanner firmware: HELLO opens a session (and after any restart every other command
// gets kSessionLost, so the host notices that a scan was lost rather than reading a different one);
// the sweep runs on the clock (scaled), the frame is rendered when the sweep ends and then served in
// chunks, each with its own CRC, as often as the host asks (that is what makes resume possible).
#include "facestation/drivers/sim_scanner_device.h"

#include <algorithm>

#include "facestation/core/error.h"

namespace facestation::drivers {

using protocol::Opcode;
using protocol::Status;

SimScannerDevice::SimScannerDevice(SimScannerOptions options) : options_(std::move(options)) {
    if (!options_.source) options_.source = make_synthetic_head_source();
    on_reset();
}

void SimScannerDevice::on_reset() {
    ++boot_id_;
    session_ = false;
    state_ = ScannerState::kIdle;
    blob_.clear();
    blob_.shrink_to_fit();
    config_ = ScannerConfig{};
}

double SimScannerDevice::sweep_seconds() const {
    return (config_.mode == ScanMode::kFine ? options_.fine_sweep_s : options_.fast_sweep_s) * options_.time_scale;
}

void SimScannerDevice::update(Clock::time_point now) {
    const double idle = std::chrono::duration<double>(now - last_packet_).count();
    if ((state_ == ScannerState::kScanning || state_ == ScannerState::kReady) &&
        idle > std::max(options_.keepalive_timeout_s * options_.time_scale, options_.keepalive_floor_real_s)) {
        // The host went quiet: like the real firmware, give the scan up rather than hold the laser on.
        state_ = ScannerState::kAborted;
        blob_.clear();
    }
    if (state_ != ScannerState::kScanning) return;
    if (std::chrono::duration<double>(now - sweep_start_).count() < sweep_seconds()) return;
    FrameRequest request{config_, sweep_lamps_, scan_id_};
    ScanImages images;
    try {
        images = options_.source(request);
    } catch (const Error&) {
        state_ = ScannerState::kAborted;
        return;
    }
    blob_ = protocol::pack_scan(images);
    info_ = {};
    info_.range_width = static_cast<std::uint16_t>(images.range.width);
    info_.range_height = static_cast<std::uint16_t>(images.range.height);
    info_.colour_width = static_cast<std::uint16_t>(images.colour.width);
    info_.colour_height = static_cast<std::uint16_t>(images.colour.height);
    info_.total_bytes = static_cast<std::uint32_t>(blob_.size());
    info_.chunk_size = options_.chunk_size;
    info_.chunk_count = static_cast<std::uint32_t>((blob_.size() + options_.chunk_size - 1) / options_.chunk_size);
    info_.scan_id = scan_id_;
    state_ = ScannerState::kReady;
    ++scans_taken_;
    // Rendering is the simulator's time, not the host's silence.
    last_packet_ = Clock::now();
}

void SimScannerDevice::answer(const protocol::Packet& request, Status status, std::span<const std::uint8_t> payload,
                              const Send& send) {
    protocol::encode_packet(static_cast<std::uint8_t>(request.opcode | protocol::kResponseBit), request.sequence, status,
                            payload, scratch_packet_);
    send(scratch_packet_);
}

void SimScannerDevice::on_bulk_out(std::span<const std::uint8_t> data, const Send& send) {
    const auto now = Clock::now();
    update(now);
    last_packet_ = now;
    auto decoded = protocol::decode_packet(data);
    if (!decoded.packet) {
        // Answer what we can read of the header, so the host retries at once instead of timing out.
        if (const auto header = protocol::peek_header(data)) {
            protocol::Packet bad;
            bad.opcode = header->opcode;
            bad.sequence = header->sequence;
            answer(bad, Status::kBadCrc, {}, send);
        }
        return;
    }
    handle(*decoded.packet, send);
    last_packet_ = Clock::now();
}

void SimScannerDevice::handle(const protocol::Packet& request, const Send& send) {
    const auto op = static_cast<Opcode>(request.opcode);
    if (op != Opcode::kHello && !session_) return answer(request, Status::kSessionLost, {}, send);
    switch (op) {
        case Opcode::kHello: {
            session_ = true;
            protocol::HelloReply reply{options_.identity, boot_id_, options_.chunk_size};
            return answer(request, Status::kOk, protocol::encode_hello_reply(reply), send);
        }
        case Opcode::kGetConfig: return answer(request, Status::kOk, protocol::encode_config(config_), send);
        case Opcode::kSetConfig: {
            const auto config = protocol::decode_config(request.payload);
            if (!config) return answer(request, Status::kBadRequest, {}, send);
            if (config->laser_power < 0 || config->laser_power > 255 || config->focus_distance_mm < 500 ||
                config->focus_distance_mm > 2500)
                return answer(request, Status::kBadConfig, {}, send);
            if (state_ == ScannerState::kScanning) return answer(request, Status::kBusy, {}, send);
            config_ = *config;
            return answer(request, Status::kOk, {}, send);
        }
        case Opcode::kStartScan: {
            if (state_ == ScannerState::kScanning) return answer(request, Status::kBusy, {}, send);
            state_ = ScannerState::kScanning;
            sweep_start_ = Clock::now();
            sweep_lamps_ = options_.lamp_levels ? options_.lamp_levels() : std::vector<double>{1.0, 1.0};
            ++scan_id_;
            blob_.clear();
            return answer(request, Status::kOk, {}, send);
        }
        case Opcode::kGetStatus: {
            protocol::StatusReply reply;
            reply.state = state_;
            reply.boot_id = boot_id_;
            if (state_ == ScannerState::kScanning) {
                const double f = std::chrono::duration<double>(Clock::now() - sweep_start_).count() / sweep_seconds();
                reply.sweep_permille = static_cast<std::uint16_t>(std::clamp(f, 0.0, 1.0) * 1000.0);
            } else if (state_ == ScannerState::kReady) {
                reply.sweep_permille = 1000;
            }
            return answer(request, Status::kOk, protocol::encode_status_reply(reply), send);
        }
        case Opcode::kGetScanInfo:
            if (state_ == ScannerState::kScanning) return answer(request, Status::kBusy, {}, send);
            if (state_ != ScannerState::kReady) return answer(request, Status::kNoScan, {}, send);
            return answer(request, Status::kOk, protocol::encode_scan_info(info_), send);
        case Opcode::kReadChunk: {
            const auto chunk = protocol::decode_chunk_request(request.payload);
            if (!chunk) return answer(request, Status::kBadRequest, {}, send);
            if (state_ != ScannerState::kReady || chunk->scan_id != info_.scan_id)
                return answer(request, Status::kNoScan, {}, send);
            if (chunk->index >= info_.chunk_count) return answer(request, Status::kBadRequest, {}, send);
            const std::size_t begin = static_cast<std::size_t>(chunk->index) * info_.chunk_size;
            const std::size_t end = std::min(blob_.size(), begin + info_.chunk_size);
            protocol::encode_chunk(info_.scan_id, chunk->index,
                                   std::span<const std::uint8_t>(blob_.data() + begin, end - begin), scratch_payload_);
            return answer(request, Status::kOk, scratch_payload_, send);
        }
        case Opcode::kAbort:
            if (state_ == ScannerState::kScanning || state_ == ScannerState::kReady) state_ = ScannerState::kAborted;
            blob_.clear();
            return answer(request, Status::kOk, {}, send);
        case Opcode::kKeepAlive: return answer(request, Status::kOk, {}, send);
    }
    answer(request, Status::kUnknownOpcode, {}, send);
}

}  // namespace facestation::drivers
