// The scanner's wire protocol over USB bulk endpoints (drivers/scanner/PROTOCOL.md): framed packets
// with magic, version, sequence number, opcode, status, payload length and CRC-32; payload encoders and
// decoders for every opcode. One implementation, used by the host driver and by the simulated device,
// so both sides parse exactly the same bytes. Decoding never trusts a length or an offset it has not
// checked (a libFuzzer target drives it with arbitrary bytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "facestation/drivers/range_scanner.h"
#include "facestation/drivers/scan_images.h"

namespace facestation::drivers::protocol {

inline constexpr std::uint16_t kMagic = 0x5346;  // "FS" on the wire (little-endian 46 53)
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 16;
inline constexpr std::size_t kTrailerSize = 4;  // CRC-32
inline constexpr std::size_t kMaxPayload = 64 * 1024;
inline constexpr std::size_t kMaxPacket = kHeaderSize + kMaxPayload + kTrailerSize;
inline constexpr std::size_t kDefaultChunkSize = 32 * 1024;
inline constexpr std::uint8_t kResponseBit = 0x80;

enum class Opcode : std::uint8_t {
    kHello = 0x01,
    kGetConfig = 0x02,
    kSetConfig = 0x03,
    kStartScan = 0x04,
    kGetStatus = 0x05,
    kGetScanInfo = 0x06,
    kReadChunk = 0x07,
    kAbort = 0x08,
    kKeepAlive = 0x09,
};

enum class Status : std::uint8_t {
    kOk = 0,
    kBusy = 1,          // the sweep is still running
    kNoScan = 2,        // no scan data to read (none taken, aborted, or lost)
    kBadRequest = 3,    // payload malformed or chunk index out of range
    kBadConfig = 4,     // configuration value out of range
    kSessionLost = 5,   // the device restarted since the last HELLO: say HELLO again
    kDeviceFault = 6,
    kUnknownOpcode = 7,
    kBadCrc = 8,        // the device received a corrupt packet
};

std::string_view opcode_name(std::uint8_t opcode);
std::string_view status_name(Status status);

struct Packet {
    std::uint8_t opcode = 0;  // Opcode, | kResponseBit in answers
    std::uint32_t sequence = 0;
    Status status = Status::kOk;
    std::vector<std::uint8_t> payload;
};

// IEEE 802.3 CRC-32 (reflected 0xEDB88320, init and final xor 0xFFFFFFFF), as zlib's crc32().
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0);

// Frames a packet (header, payload, CRC). Precondition: payload.size() <= kMaxPayload.
std::vector<std::uint8_t> encode_packet(const Packet& packet);
void encode_packet(std::uint8_t opcode, std::uint32_t sequence, Status status, std::span<const std::uint8_t> payload,
                   std::vector<std::uint8_t>& out);

enum class DecodeError : std::uint8_t { kNone, kTruncated, kBadMagic, kBadVersion, kTooLong, kBadCrc, kTrailingBytes, kReservedSet };
std::string_view decode_error_name(DecodeError error);

struct DecodeResult {
    std::optional<Packet> packet;
    DecodeError error = DecodeError::kNone;
};

// Decodes exactly one packet filling `bytes` (one bulk transfer carries one packet).
DecodeResult decode_packet(std::span<const std::uint8_t> bytes);

// Reads the header fields without checking the CRC (for the simulated bus's fault triggers).
struct HeaderView {
    std::uint8_t opcode = 0;
    std::uint32_t sequence = 0;
    std::uint32_t payload_length = 0;
};
std::optional<HeaderView> peek_header(std::span<const std::uint8_t> bytes);

// ---- payloads ----

struct HelloReply {
    ScannerIdentity identity;
    std::uint32_t boot_id = 0;
    std::uint32_t max_chunk = 0;
};
std::vector<std::uint8_t> encode_hello_reply(const HelloReply& reply);
std::optional<HelloReply> decode_hello_reply(std::span<const std::uint8_t> payload);

std::vector<std::uint8_t> encode_config(const ScannerConfig& config);
std::optional<ScannerConfig> decode_config(std::span<const std::uint8_t> payload);

struct StatusReply {
    ScannerState state = ScannerState::kIdle;
    std::uint16_t sweep_permille = 0;
    std::uint32_t boot_id = 0;
};
std::vector<std::uint8_t> encode_status_reply(const StatusReply& reply);
std::optional<StatusReply> decode_status_reply(std::span<const std::uint8_t> payload);

// The layout of the scan data blob: xyz (range w x h x 3 float32 LE), validity (w x h bytes), colour
// (cw x ch x 3 bytes), cut into chunk_count chunks of chunk_size bytes (the last one shorter).
struct ScanInfo {
    std::uint16_t range_width = 0, range_height = 0;
    std::uint16_t colour_width = 0, colour_height = 0;
    std::uint32_t total_bytes = 0;
    std::uint32_t chunk_size = 0;
    std::uint32_t chunk_count = 0;
    std::uint32_t scan_id = 0;
};
std::vector<std::uint8_t> encode_scan_info(const ScanInfo& info);
// Also checks consistency: total_bytes matches the image sizes, chunk_count matches total / size.
std::optional<ScanInfo> decode_scan_info(std::span<const std::uint8_t> payload);
std::size_t scan_blob_size(int range_width, int range_height, int colour_width, int colour_height);

std::vector<std::uint8_t> encode_chunk_request(std::uint32_t scan_id, std::uint32_t index);
struct ChunkRequest {
    std::uint32_t scan_id = 0;
    std::uint32_t index = 0;
};
std::optional<ChunkRequest> decode_chunk_request(std::span<const std::uint8_t> payload);

// A chunk answer: scan id, index, CRC-32 of the data (end to end: computed from the image on the
// device, checked after reassembly on the host), then the data.
struct ChunkView {
    std::uint32_t scan_id = 0;
    std::uint32_t index = 0;
    std::uint32_t data_crc = 0;
    std::span<const std::uint8_t> data;
};
inline constexpr std::size_t kChunkHeaderSize = 12;
void encode_chunk(std::uint32_t scan_id, std::uint32_t index, std::span<const std::uint8_t> data,
                  std::vector<std::uint8_t>& payload);
std::optional<ChunkView> decode_chunk(std::span<const std::uint8_t> payload);

// Blob <-> images. unpack_scan returns nullopt when the blob size does not match `info`.
std::vector<std::uint8_t> pack_scan(const ScanImages& images);
std::optional<ScanImages> unpack_scan(const ScanInfo& info, std::span<const std::uint8_t> blob);

}  // namespace facestation::drivers::protocol
