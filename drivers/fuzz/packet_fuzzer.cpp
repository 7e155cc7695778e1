// libFuzzer target for the byte-level decoders of the device layer: the scanner packet decoder and
// every payload decoder (host side: answers; device side: requests), and the Enttec DMX receive
// state machine. Arbitrary bytes must never crash, hang or read out of bounds (built with ASan and
// UBSan), and whatever decodes must re-encode to the same bytes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "facestation/drivers/enttec_protocol.h"
#include "facestation/drivers/scanner_protocol.h"

using namespace facestation::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::span<const std::uint8_t> bytes(data, size);
    protocol::peek_header(bytes);
    const auto decoded = protocol::decode_packet(bytes);
    if (decoded.packet) {
        if (protocol::encode_packet(*decoded.packet) != std::vector<std::uint8_t>(bytes.begin(), bytes.end())) std::abort();
        const auto& p = decoded.packet->payload;
        protocol::decode_hello_reply(p);
        protocol::decode_config(p);
        protocol::decode_status_reply(p);
        protocol::decode_chunk_request(p);
        protocol::decode_chunk(p);
        if (const auto info = protocol::decode_scan_info(p)) {
            // A plausible info must describe a blob that unpacks exactly when the sizes agree.
            if (info->total_bytes <= 4u << 20) {
                std::vector<std::uint8_t> blob(info->total_bytes);
                if (!protocol::unpack_scan(*info, blob)) std::abort();
            }
        }
    }
    // The raw bytes as payloads too (the fuzzer rarely gets a CRC right).
    protocol::decode_hello_reply(bytes);
    protocol::decode_config(bytes);
    protocol::decode_status_reply(bytes);
    protocol::decode_scan_info(bytes);
    protocol::decode_chunk(bytes);
    enttec::Parser parser;
    parser.feed(bytes);
    while (parser.next()) {
    }
    return 0;
}
