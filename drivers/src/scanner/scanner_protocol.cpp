// Packet framing and payload codecs of the scanner protocol (PROTOCOL.md). All multi-byte fields are
// little-endian; every read is bounds-checked against the span it comes from.
#include "facestation/drivers/scanner_protocol.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>

namespace facestation::drivers::protocol {

namespace {

// Slice-by-8 tables: the host checks ~5 MB per FINE scan twice (packet and chunk CRC), so the
// byte-at-a-time loop would be most of the simulated scan's CPU time.
struct CrcTables {
    std::array<std::array<std::uint32_t, 256>, 8> t{};
    CrcTables() {
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[0][i] = c;
        }
        for (std::uint32_t i = 0; i < 256; ++i)
            for (std::size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
    }
};
const CrcTables& crc_tables() {
    static const CrcTables tables;
    return tables;
}

class Writer {
public:
    explicit Writer(std::vector<std::uint8_t>& out) : out_(out) {}
    void u8(std::uint8_t v) { out_.push_back(v); }
    void u16(std::uint16_t v) {
        out_.push_back(static_cast<std::uint8_t>(v));
        out_.push_back(static_cast<std::uint8_t>(v >> 8));
    }
    void u32(std::uint32_t v) {
        for (int i = 0; i < 4; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    }
    void str(const std::string& s) {
        const auto n = static_cast<std::uint8_t>(std::min<std::size_t>(s.size(), 255));
        u8(n);
        out_.insert(out_.end(), s.begin(), s.begin() + n);
    }

private:
    std::vector<std::uint8_t>& out_;
};

class Reader {
public:
    explicit Reader(std::span<const std::uint8_t> in) : in_(in) {}
    bool ok() const { return ok_; }
    bool at_end() const { return ok_ && pos_ == in_.size(); }
    std::uint8_t u8() { return need(1) ? in_[pos_++] : 0; }
    std::uint16_t u16() {
        if (!need(2)) return 0;
        const auto v = static_cast<std::uint16_t>(in_[pos_] | (in_[pos_ + 1] << 8));
        pos_ += 2;
        return v;
    }
    std::uint32_t u32() {
        if (!need(4)) return 0;
        std::uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(in_[pos_ + i]) << (8 * i);
        pos_ += 4;
        return v;
    }
    std::string str() {
        const std::size_t n = u8();
        if (!need(n)) return {};
        std::string s(reinterpret_cast<const char*>(in_.data() + pos_), n);
        pos_ += n;
        return s;
    }
    std::span<const std::uint8_t> rest() {
        auto r = ok_ ? in_.subspan(pos_) : std::span<const std::uint8_t>();
        pos_ = in_.size();
        return r;
    }

private:
    bool need(std::size_t n) {
        if (!ok_ || in_.size() - pos_ < n) ok_ = false;
        return ok_;
    }
    std::span<const std::uint8_t> in_;
    std::size_t pos_ = 0;
    bool ok_ = true;
};

std::uint32_t load_u32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc) {
    const auto& t = crc_tables().t;
    std::uint32_t c = ~crc;
    const std::uint8_t* p = data.data();
    std::size_t n = data.size();
    while (n >= 8) {
        const std::uint32_t lo = load_u32(p) ^ c;
        const std::uint32_t hi = load_u32(p + 4);
        c = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^ t[3][hi & 0xFF] ^
            t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
        p += 8;
        n -= 8;
    }
    while (n--) c = t[0][(c ^ *p++) & 0xFF] ^ (c >> 8);
    return ~c;
}

std::string_view opcode_name(std::uint8_t opcode) {
    switch (static_cast<Opcode>(opcode & ~kResponseBit)) {
        case Opcode::kHello: return "HELLO";
        case Opcode::kGetConfig: return "GET_CONFIG";
        case Opcode::kSetConfig: return "SET_CONFIG";
        case Opcode::kStartScan: return "START_SCAN";
        case Opcode::kGetStatus: return "GET_STATUS";
        case Opcode::kGetScanInfo: return "GET_SCAN_INFO";
        case Opcode::kReadChunk: return "READ_CHUNK";
        case Opcode::kAbort: return "ABORT";
        case Opcode::kKeepAlive: return "KEEP_ALIVE";
    }
    return "UNKNOWN";
}

std::string_view status_name(Status status) {
    switch (status) {
        case Status::kOk: return "ok";
        case Status::kBusy: return "busy";
        case Status::kNoScan: return "no scan";
        case Status::kBadRequest: return "bad request";
        case Status::kBadConfig: return "bad configuration";
        case Status::kSessionLost: return "session lost (device restarted)";
        case Status::kDeviceFault: return "device fault";
        case Status::kUnknownOpcode: return "unknown opcode";
        case Status::kBadCrc: return "bad CRC";
    }
    return "unknown status";
}

std::string_view decode_error_name(DecodeError error) {
    switch (error) {
        case DecodeError::kNone: return "none";
        case DecodeError::kTruncated: return "truncated packet";
        case DecodeError::kBadMagic: return "bad magic";
        case DecodeError::kBadVersion: return "unsupported protocol version";
        case DecodeError::kTooLong: return "payload length over the maximum";
        case DecodeError::kBadCrc: return "CRC-32 mismatch";
        case DecodeError::kTrailingBytes: return "bytes after the packet";
        case DecodeError::kReservedSet: return "reserved header bits set";
    }
    return "unknown";
}

void encode_packet(std::uint8_t opcode, std::uint32_t sequence, Status status, std::span<const std::uint8_t> payload,
                   std::vector<std::uint8_t>& out) {
    out.clear();
    out.reserve(kHeaderSize + payload.size() + kTrailerSize);
    Writer w(out);
    w.u16(kMagic);
    w.u8(kVersion);
    w.u8(opcode);
    w.u32(sequence);
    w.u8(static_cast<std::uint8_t>(status));
    w.u8(0);   // flags (reserved)
    w.u16(0);  // reserved
    w.u32(static_cast<std::uint32_t>(payload.size()));
    out.insert(out.end(), payload.begin(), payload.end());
    w.u32(crc32(out));
}

std::vector<std::uint8_t> encode_packet(const Packet& packet) {
    std::vector<std::uint8_t> out;
    encode_packet(packet.opcode, packet.sequence, packet.status, packet.payload, out);
    return out;
}

std::optional<HeaderView> peek_header(std::span<const std::uint8_t> bytes) {
    if (bytes.size() < kHeaderSize) return std::nullopt;
    Reader r(bytes.first(kHeaderSize));
    if (r.u16() != kMagic) return std::nullopt;
    r.u8();
    HeaderView h;
    h.opcode = r.u8();
    h.sequence = r.u32();
    r.u8();
    r.u8();
    r.u16();
    h.payload_length = r.u32();
    return h;
}

DecodeResult decode_packet(std::span<const std::uint8_t> bytes) {
    DecodeResult result;
    if (bytes.size() < kHeaderSize + kTrailerSize) {
        result.error = DecodeError::kTruncated;
        return result;
    }
    Reader r(bytes);
    if (r.u16() != kMagic) {
        result.error = DecodeError::kBadMagic;
        return result;
    }
    if (r.u8() != kVersion) {
        result.error = DecodeError::kBadVersion;
        return result;
    }
    Packet p;
    p.opcode = r.u8();
    p.sequence = r.u32();
    p.status = static_cast<Status>(r.u8());
    // Flags and reserved bytes must be zero: a version-1 peer that sets them speaks something else,
    // and accepting them would make two different byte strings decode to the same packet.
    const std::uint8_t flags = r.u8();
    const std::uint16_t reserved = r.u16();
    const std::uint32_t length = r.u32();
    if (length > kMaxPayload) {
        result.error = DecodeError::kTooLong;
        return result;
    }
    const std::size_t total = kHeaderSize + length + kTrailerSize;
    if (bytes.size() < total) {
        result.error = DecodeError::kTruncated;
        return result;
    }
    if (bytes.size() > total) {
        result.error = DecodeError::kTrailingBytes;
        return result;
    }
    const std::uint32_t expected = load_u32(bytes.data() + kHeaderSize + length);
    if (crc32(bytes.first(kHeaderSize + length)) != expected) {
        result.error = DecodeError::kBadCrc;
        return result;
    }
    if (flags != 0 || reserved != 0) {
        result.error = DecodeError::kReservedSet;
        return result;
    }
    p.payload.assign(bytes.begin() + kHeaderSize, bytes.begin() + static_cast<std::ptrdiff_t>(kHeaderSize + length));
    result.packet = std::move(p);
    return result;
}

std::vector<std::uint8_t> encode_hello_reply(const HelloReply& reply) {
    std::vector<std::uint8_t> out;
    Writer w(out);
    w.str(reply.identity.model);
    w.str(reply.identity.serial);
    w.str(reply.identity.firmware);
    w.u32(reply.boot_id);
    w.u32(reply.max_chunk);
    return out;
}

std::optional<HelloReply> decode_hello_reply(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    HelloReply h;
    h.identity.model = r.str();
    h.identity.serial = r.str();
    h.identity.firmware = r.str();
    h.boot_id = r.u32();
    h.max_chunk = r.u32();
    if (!r.at_end()) return std::nullopt;
    return h;
}

std::vector<std::uint8_t> encode_config(const ScannerConfig& c) {
    std::vector<std::uint8_t> out;
    Writer w(out);
    w.u8(static_cast<std::uint8_t>(c.lens));
    w.u8(static_cast<std::uint8_t>(c.mode));
    w.u16(static_cast<std::uint16_t>(c.laser_power));
    w.u8(c.auto_focus ? 1 : 0);
    w.u16(static_cast<std::uint16_t>(c.focus_distance_mm));
    return out;
}

std::optional<ScannerConfig> decode_config(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    ScannerConfig c;
    const auto lens = r.u8();
    const auto mode = r.u8();
    c.laser_power = r.u16();
    c.auto_focus = r.u8() != 0;
    c.focus_distance_mm = r.u16();
    if (!r.at_end() || lens > 2 || mode > 1) return std::nullopt;
    c.lens = static_cast<ScannerLens>(lens);
    c.mode = static_cast<ScanMode>(mode);
    return c;
}

std::vector<std::uint8_t> encode_status_reply(const StatusReply& s) {
    std::vector<std::uint8_t> out;
    Writer w(out);
    w.u8(static_cast<std::uint8_t>(s.state));
    w.u16(s.sweep_permille);
    w.u32(s.boot_id);
    return out;
}

std::optional<StatusReply> decode_status_reply(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    StatusReply s;
    const auto state = r.u8();
    s.sweep_permille = r.u16();
    s.boot_id = r.u32();
    if (!r.at_end() || state > 3 || s.sweep_permille > 1000) return std::nullopt;
    s.state = static_cast<ScannerState>(state);
    return s;
}

std::size_t scan_blob_size(int range_width, int range_height, int colour_width, int colour_height) {
    const auto r = static_cast<std::size_t>(range_width) * static_cast<std::size_t>(range_height);
    const auto c = static_cast<std::size_t>(colour_width) * static_cast<std::size_t>(colour_height);
    return r * (3 * sizeof(float) + 1) + 3 * c;
}

std::vector<std::uint8_t> encode_scan_info(const ScanInfo& i) {
    std::vector<std::uint8_t> out;
    Writer w(out);
    w.u16(i.range_width);
    w.u16(i.range_height);
    w.u16(i.colour_width);
    w.u16(i.colour_height);
    w.u32(i.total_bytes);
    w.u32(i.chunk_size);
    w.u32(i.chunk_count);
    w.u32(i.scan_id);
    return out;
}

std::optional<ScanInfo> decode_scan_info(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    ScanInfo i;
    i.range_width = r.u16();
    i.range_height = r.u16();
    i.colour_width = r.u16();
    i.colour_height = r.u16();
    i.total_bytes = r.u32();
    i.chunk_size = r.u32();
    i.chunk_count = r.u32();
    i.scan_id = r.u32();
    if (!r.at_end()) return std::nullopt;
    if (i.total_bytes != scan_blob_size(i.range_width, i.range_height, i.colour_width, i.colour_height)) return std::nullopt;
    if (i.chunk_size == 0 || i.chunk_size > kMaxPayload - kChunkHeaderSize) return std::nullopt;
    const std::uint64_t count = (static_cast<std::uint64_t>(i.total_bytes) + i.chunk_size - 1) / i.chunk_size;
    if (count != i.chunk_count) return std::nullopt;
    return i;
}

std::vector<std::uint8_t> encode_chunk_request(std::uint32_t scan_id, std::uint32_t index) {
    std::vector<std::uint8_t> out;
    Writer w(out);
    w.u32(scan_id);
    w.u32(index);
    return out;
}

std::optional<ChunkRequest> decode_chunk_request(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    ChunkRequest c;
    c.scan_id = r.u32();
    c.index = r.u32();
    if (!r.at_end()) return std::nullopt;
    return c;
}

void encode_chunk(std::uint32_t scan_id, std::uint32_t index, std::span<const std::uint8_t> data,
                  std::vector<std::uint8_t>& payload) {
    payload.clear();
    payload.reserve(kChunkHeaderSize + data.size());
    Writer w(payload);
    w.u32(scan_id);
    w.u32(index);
    w.u32(crc32(data));
    payload.insert(payload.end(), data.begin(), data.end());
}

std::optional<ChunkView> decode_chunk(std::span<const std::uint8_t> payload) {
    Reader r(payload);
    ChunkView c;
    c.scan_id = r.u32();
    c.index = r.u32();
    c.data_crc = r.u32();
    if (!r.ok()) return std::nullopt;
    c.data = r.rest();
    return c;
}

std::vector<std::uint8_t> pack_scan(const ScanImages& s) {
    std::vector<std::uint8_t> blob(s.payload_bytes());
    std::uint8_t* p = blob.data();
    // float32 little-endian on the wire; the hosts we build for are little-endian (static_assert below).
    static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");
    std::memcpy(p, s.range.xyz.data(), s.range.xyz.size() * sizeof(float));
    p += s.range.xyz.size() * sizeof(float);
    std::memcpy(p, s.range.valid.data(), s.range.valid.size());
    p += s.range.valid.size();
    std::memcpy(p, s.colour.rgb.data(), s.colour.rgb.size());
    return blob;
}

std::optional<ScanImages> unpack_scan(const ScanInfo& info, std::span<const std::uint8_t> blob) {
    if (blob.size() != scan_blob_size(info.range_width, info.range_height, info.colour_width, info.colour_height))
        return std::nullopt;
    ScanImages s;
    const auto n = static_cast<std::size_t>(info.range_width) * info.range_height;
    s.range.width = info.range_width;
    s.range.height = info.range_height;
    s.range.xyz.resize(3 * n);
    s.range.valid.resize(n);
    s.colour.width = info.colour_width;
    s.colour.height = info.colour_height;
    s.colour.rgb.resize(static_cast<std::size_t>(info.colour_width) * info.colour_height * 3);
    const std::uint8_t* p = blob.data();
    std::memcpy(s.range.xyz.data(), p, 3 * n * sizeof(float));
    p += 3 * n * sizeof(float);
    std::memcpy(s.range.valid.data(), p, n);
    p += n;
    std::memcpy(s.colour.rgb.data(), p, s.colour.rgb.size());
    return s;
}

}  // namespace facestation::drivers::protocol
