// Enttec DMX USB Pro message framing (Enttec DMX USB Pro API 1.44): 0x7E, label, length (LSB, MSB), payload,
// 0xE7. The encoder and the receive state machine are shared by the host rig and the simulated widget.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace facestation::drivers::enttec {

inline constexpr std::uint8_t kStartOfMessage = 0x7E;
inline constexpr std::uint8_t kEndOfMessage = 0xE7;
inline constexpr std::size_t kMaxData = 600;

inline constexpr std::uint8_t kLabelGetParameters = 3;
inline constexpr std::uint8_t kLabelSetParameters = 4;
inline constexpr std::uint8_t kLabelReceivedDmx = 5;
inline constexpr std::uint8_t kLabelSendDmx = 6;
inline constexpr std::uint8_t kLabelReceiveOnChange = 8;
inline constexpr std::uint8_t kLabelGetSerial = 10;

struct Message {
    std::uint8_t label = 0;
    std::vector<std::uint8_t> data;
};

// Precondition: data.size() <= kMaxData.
std::vector<std::uint8_t> encode(std::uint8_t label, std::span<const std::uint8_t> data);

// A label 6 frame: start code 0 then the slot values (channel 1 = slot 1), padded to the API's
// minimum of 24 slots.
std::vector<std::uint8_t> encode_dmx_output(std::span<const std::uint8_t> slots);

// Receive state machine (OLA's): hunts for 0x7E, reads label and length, the payload, and drops the
// message unless the next byte is 0xE7. Feed bytes as they arrive; take whole messages out.
class Parser {
public:
    void feed(std::span<const std::uint8_t> bytes);
    std::optional<Message> next();
    std::uint64_t dropped_messages() const { return dropped_; }

private:
    enum class State { kHunt, kLabel, kLenLo, kLenHi, kData, kEnd };
    State state_ = State::kHunt;
    Message current_;
    std::size_t length_ = 0;
    std::vector<Message> ready_;
    std::size_t ready_pos_ = 0;
    std::uint64_t dropped_ = 0;
};

}  // namespace facestation::drivers::enttec
