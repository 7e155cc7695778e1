// The shared packet and payload codecs: known CRC, round trips, and every way decoding refuses bytes.
#include "facestation/drivers/scanner_protocol.h"

#include <gtest/gtest.h>

#include <string>

namespace facestation::drivers::protocol {
namespace {

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

TEST(Crc32, MatchesTheIeeeCheckValue) {
    EXPECT_EQ(crc32(bytes_of("123456789")), 0xCBF43926u);
    EXPECT_EQ(crc32({}), 0u);
}

TEST(Crc32, IsIncremental) {
    const auto all = bytes_of("the quick brown fox jumps over the lazy dog");
    const std::span<const std::uint8_t> s(all);
    EXPECT_EQ(crc32(s.subspan(10), crc32(s.first(10))), crc32(s));
}

TEST(Packet, RoundTrips) {
    Packet p{static_cast<std::uint8_t>(Opcode::kReadChunk) | kResponseBit, 0xDEADBEEF, Status::kBusy, bytes_of("payload")};
    const auto wire = encode_packet(p);
    ASSERT_EQ(wire.size(), kHeaderSize + p.payload.size() + kTrailerSize);
    const auto d = decode_packet(wire);
    ASSERT_TRUE(d.packet) << decode_error_name(d.error);
    EXPECT_EQ(d.packet->opcode, p.opcode);
    EXPECT_EQ(d.packet->sequence, p.sequence);
    EXPECT_EQ(d.packet->status, p.status);
    EXPECT_EQ(d.packet->payload, p.payload);
}

TEST(Packet, RejectsEveryCorruption) {
    const auto wire = encode_packet(Packet{1, 7, Status::kOk, bytes_of("abc")});
    for (std::size_t i = 0; i < wire.size(); ++i) {
        auto bad = wire;
        bad[i] ^= 0x01;
        EXPECT_FALSE(decode_packet(bad).packet) << "flipped byte " << i;
    }
    EXPECT_EQ(decode_packet(std::span(wire).first(wire.size() - 1)).error, DecodeError::kTruncated);
    auto longer = wire;
    longer.push_back(0);
    EXPECT_EQ(decode_packet(longer).error, DecodeError::kTrailingBytes);
    // Found by the fuzzer: reserved header bytes set, yet a correct CRC. Accepting it made two byte
    // strings decode to one packet; it must be refused.
    const std::vector<std::uint8_t> reserved_set = {0x46, 0x53, 0x01, 0x86, 0x06, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00,
                                                    0x40, 0x01, 0x00, 0x00, 0x00, 0xc2, 0xb5, 0x6b, 0x8a, 0xe0};
    EXPECT_EQ(decode_packet(reserved_set).error, DecodeError::kReservedSet);
    auto magic = wire;
    magic[0] ^= 0xFF;
    EXPECT_EQ(decode_packet(magic).error, DecodeError::kBadMagic);
    auto crc = wire;
    crc[kHeaderSize] ^= 0x10;
    EXPECT_EQ(decode_packet(crc).error, DecodeError::kBadCrc);
}

TEST(Packet, RejectsALengthOverTheMaximum) {
    auto wire = encode_packet(Packet{1, 7, Status::kOk, {}});
    wire[12] = 0xFF;
    wire[13] = 0xFF;
    wire[14] = 0xFF;
    EXPECT_EQ(decode_packet(wire).error, DecodeError::kTooLong);
}

TEST(Payloads, RoundTrip) {
    const HelloReply hello{{"VIVID", "S1", "1.0"}, 3, 32768};
    const auto h = decode_hello_reply(encode_hello_reply(hello));
    ASSERT_TRUE(h);
    EXPECT_EQ(h->identity.model, "VIVID");
    EXPECT_EQ(h->boot_id, 3u);

    ScannerConfig c;
    c.lens = ScannerLens::kTele;
    c.mode = ScanMode::kFast;
    c.laser_power = 200;
    c.auto_focus = false;
    c.focus_distance_mm = 900;
    EXPECT_EQ(decode_config(encode_config(c)), c);

    const StatusReply s{ScannerState::kScanning, 500, 9};
    const auto s2 = decode_status_reply(encode_status_reply(s));
    ASSERT_TRUE(s2);
    EXPECT_EQ(s2->sweep_permille, 500);

    ScanInfo info{320, 240, 640, 480, 0, 32768, 0, 5};
    info.total_bytes = static_cast<std::uint32_t>(scan_blob_size(320, 240, 640, 480));
    info.chunk_count = (info.total_bytes + info.chunk_size - 1) / info.chunk_size;
    const auto i2 = decode_scan_info(encode_scan_info(info));
    ASSERT_TRUE(i2);
    EXPECT_EQ(i2->chunk_count, info.chunk_count);
    info.chunk_count += 1;
    EXPECT_FALSE(decode_scan_info(encode_scan_info(info)));

    std::vector<std::uint8_t> payload;
    const auto data = bytes_of("chunk data");
    encode_chunk(5, 2, data, payload);
    const auto chunk = decode_chunk(payload);
    ASSERT_TRUE(chunk);
    EXPECT_EQ(chunk->index, 2u);
    EXPECT_EQ(chunk->data_crc, crc32(data));
    EXPECT_TRUE(std::equal(chunk->data.begin(), chunk->data.end(), data.begin()));
}

TEST(Payloads, RejectMalformedConfig) {
    auto wire = encode_config(ScannerConfig{});
    wire[0] = 9;  // no such lens
    EXPECT_FALSE(decode_config(wire));
    wire.pop_back();
    EXPECT_FALSE(decode_config(wire));
}

TEST(ScanBlob, PacksAndUnpacks) {
    ScanImages s;
    s.range = {2, 1, {1, 2, 3, 4, 5, 6}, {1, 0}};
    s.colour = {1, 1, {9, 8, 7}};
    const auto blob = pack_scan(s);
    ScanInfo info{2, 1, 1, 1, static_cast<std::uint32_t>(blob.size()), 4, 0, 1};
    const auto back = unpack_scan(info, blob);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->range.xyz, s.range.xyz);
    EXPECT_EQ(back->range.valid, s.range.valid);
    EXPECT_EQ(back->colour.rgb, s.colour.rgb);
    EXPECT_FALSE(unpack_scan(info, std::span(blob).first(blob.size() - 1)));
}

}  // namespace
}  // namespace facestation::drivers::protocol
