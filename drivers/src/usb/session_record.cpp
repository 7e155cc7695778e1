// Recording decorator and replay backend of UsbTransport (see session_record.h).
#include "facestation/drivers/session_record.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>

#include "facestation/core/error.h"
#include "facestation/drivers/scanner_protocol.h"

namespace facestation::drivers {

namespace {

constexpr char kMagic[8] = {'F', 'S', 'U', 'S', 'B', 'R', 'E', 'C'};
constexpr std::uint8_t kOut = 1, kIn = 2;

class RecordingTransport final : public UsbTransport {
public:
    RecordingTransport(std::unique_ptr<UsbTransport> inner, const std::string& path)
        : inner_(std::move(inner)), file_(path, std::ios::binary | std::ios::trunc), path_(path) {
        if (!file_) throw_error(ErrorCode::kIo, "recording: cannot create " + path);
        file_.write(kMagic, sizeof kMagic);
    }

    void open() override { inner_->open(); }
    void close() override { inner_->close(); }
    bool is_open() const override { return inner_->is_open(); }

    TransferResult bulk_out(std::span<const std::uint8_t> data, int timeout_ms) override {
        auto r = inner_->bulk_out(data, timeout_ms);
        write(kOut, r.status, data.first(r.status == TransferStatus::kOk ? data.size() : 0));
        return r;
    }

    TransferResult bulk_in(std::span<std::uint8_t> buffer, int timeout_ms) override {
        auto r = inner_->bulk_in(buffer, timeout_ms);
        // Empty polls (the host draining, waiting) carry nothing worth replaying.
        if (r.status != TransferStatus::kTimeout) write(kIn, r.status, buffer.first(r.bytes));
        return r;
    }

    TransferResult clear_halt(Endpoint endpoint) override { return inner_->clear_halt(endpoint); }
    TransferResult reset() override { return inner_->reset(); }
    void set_hotplug_callback(HotplugCallback callback) override { inner_->set_hotplug_callback(std::move(callback)); }
    UsbDeviceInfo info() const override { return inner_->info(); }

private:
    void write(std::uint8_t direction, TransferStatus status, std::span<const std::uint8_t> bytes) {
        const std::uint8_t head[2] = {direction, static_cast<std::uint8_t>(status)};
        const auto n = static_cast<std::uint32_t>(bytes.size());
        const std::uint8_t len[4] = {static_cast<std::uint8_t>(n), static_cast<std::uint8_t>(n >> 8),
                                     static_cast<std::uint8_t>(n >> 16), static_cast<std::uint8_t>(n >> 24)};
        file_.write(reinterpret_cast<const char*>(head), 2);
        file_.write(reinterpret_cast<const char*>(len), 4);
        file_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
        if (!file_) throw_error(ErrorCode::kIo, "recording: cannot write " + path_);
    }

    std::unique_ptr<UsbTransport> inner_;
    std::ofstream file_;
    std::string path_;
};

// One recorded request and the answers that followed it.
struct Exchange {
    std::uint8_t opcode = 0;
    std::vector<std::vector<std::uint8_t>> answers;
};

class ReplayTransport final : public UsbTransport {
public:
    explicit ReplayTransport(const std::string& path) : path_(path) {
        if (!std::filesystem::exists(path)) throw_error(ErrorCode::kNotFound, "replay: no recording " + path);
        std::ifstream in(path, std::ios::binary);
        char magic[8] = {};
        in.read(magic, sizeof magic);
        if (!in || std::memcmp(magic, kMagic, sizeof magic) != 0) throw_error(ErrorCode::kCorrupt, "replay: " + path + " is not a recording");
        for (;;) {
            std::uint8_t head[6];
            in.read(reinterpret_cast<char*>(head), 6);
            if (in.gcount() == 0) break;
            if (in.gcount() != 6) throw_error(ErrorCode::kCorrupt, "replay: " + path + " is truncated");
            const std::uint32_t n = head[2] | (head[3] << 8) | (head[4] << 16) | (static_cast<std::uint32_t>(head[5]) << 24);
            if (n > protocol::kMaxPacket) throw_error(ErrorCode::kCorrupt, "replay: " + path + ": oversized record");
            std::vector<std::uint8_t> bytes(n);
            in.read(reinterpret_cast<char*>(bytes.data()), n);
            if (static_cast<std::uint32_t>(in.gcount()) != n) throw_error(ErrorCode::kCorrupt, "replay: " + path + " is truncated");
            if (static_cast<TransferStatus>(head[1]) != TransferStatus::kOk) continue;
            if (head[0] == kOut) {
                const auto h = protocol::peek_header(bytes);
                exchanges_.push_back({h ? h->opcode : std::uint8_t{0}, {}});
            } else if (head[0] == kIn && !exchanges_.empty()) {
                exchanges_.back().answers.push_back(std::move(bytes));
            }
        }
    }

    void open() override { open_ = true; }
    void close() override { open_ = false; }
    bool is_open() const override { return open_; }

    TransferResult bulk_out(std::span<const std::uint8_t> data, int) override {
        const auto decoded = protocol::decode_packet(data);
        if (!decoded.packet) return {TransferStatus::kError, 0, "replay: the host sent a malformed packet"};
        const auto& request = *decoded.packet;
        const auto* exchange = match(request.opcode);
        if (!exchange && request.opcode == static_cast<std::uint8_t>(protocol::Opcode::kKeepAlive)) {
            // The replaying host probed an idle session where the recorded one did not: a live
            // scanner would just say yes.
            pending_.push_back(protocol::encode_packet(
                {static_cast<std::uint8_t>(request.opcode | protocol::kResponseBit), request.sequence, protocol::Status::kOk, {}}));
            return {TransferStatus::kOk, data.size(), {}};
        }
        if (!exchange)
            return {TransferStatus::kError, 0,
                    "replay diverged: the host sent " + std::string(protocol::opcode_name(request.opcode)) + " (" + path_ + ")"};
        for (const auto& answer : exchange->answers) {
            auto a = protocol::decode_packet(answer);
            if (!a.packet) continue;
            a.packet->sequence = request.sequence;
            pending_.push_back(protocol::encode_packet(*a.packet));
        }
        return {TransferStatus::kOk, data.size(), {}};
    }

    TransferResult bulk_in(std::span<std::uint8_t> buffer, int) override {
        if (pending_.empty()) return {TransferStatus::kTimeout, 0, "replay: nothing recorded"};
        auto next = std::move(pending_.front());
        pending_.erase(pending_.begin());
        if (next.size() > buffer.size()) return {TransferStatus::kOverflow, 0, "replay: recorded answer too long"};
        std::copy(next.begin(), next.end(), buffer.begin());
        return {TransferStatus::kOk, next.size(), {}};
    }

    TransferResult clear_halt(Endpoint) override { return {}; }
    TransferResult reset() override { return {}; }
    void set_hotplug_callback(HotplugCallback) override {}
    UsbDeviceInfo info() const override { return {0, 0, "replay", path_}; }

private:
    static bool is_poll(std::uint8_t opcode) {
        return opcode == static_cast<std::uint8_t>(protocol::Opcode::kGetStatus) ||
               opcode == static_cast<std::uint8_t>(protocol::Opcode::kKeepAlive);
    }

    const Exchange* match(std::uint8_t opcode) {
        // The next recorded exchange of this opcode, skipping only polls.
        for (std::size_t i = cursor_; i < exchanges_.size(); ++i) {
            if (exchanges_[i].opcode == opcode) {
                cursor_ = i + 1;
                if (is_poll(opcode)) last_poll_ = i;
                return &exchanges_[i];
            }
            if (!is_poll(exchanges_[i].opcode)) break;
        }
        // An extra poll: answer as the scanner last did.
        if (is_poll(opcode) && last_poll_ && exchanges_[*last_poll_].opcode == opcode) return &exchanges_[*last_poll_];
        return nullptr;
    }

    std::string path_;
    std::vector<Exchange> exchanges_;
    std::size_t cursor_ = 0;
    std::optional<std::size_t> last_poll_;
    std::vector<std::vector<std::uint8_t>> pending_;
    bool open_ = false;
};

}  // namespace

std::unique_ptr<UsbTransport> make_recording_transport(std::unique_ptr<UsbTransport> inner, const std::string& path) {
    return std::make_unique<RecordingTransport>(std::move(inner), path);
}

std::unique_ptr<UsbTransport> make_replay_transport(const std::string& path) {
    return std::make_unique<ReplayTransport>(path);
}

}  // namespace facestation::drivers
