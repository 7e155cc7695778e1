// Enttec DMX USB Pro framing: encoder and OLA-style receive state machine.
#include "facestation/drivers/enttec_protocol.h"

#include <algorithm>
#include <cassert>

namespace facestation::drivers::enttec {

std::vector<std::uint8_t> encode(std::uint8_t label, std::span<const std::uint8_t> data) {
    assert(data.size() <= kMaxData);
    std::vector<std::uint8_t> out;
    out.reserve(data.size() + 5);
    out.push_back(kStartOfMessage);
    out.push_back(label);
    out.push_back(static_cast<std::uint8_t>(data.size() & 0xFF));
    out.push_back(static_cast<std::uint8_t>(data.size() >> 8));
    out.insert(out.end(), data.begin(), data.end());
    out.push_back(kEndOfMessage);
    return out;
}

std::vector<std::uint8_t> encode_dmx_output(std::span<const std::uint8_t> slots) {
    // Start code 0x00 (dimmer data), then at least 24 slots: the API's minimum frame is 25 bytes.
    std::vector<std::uint8_t> data(1 + std::max<std::size_t>(24, std::min<std::size_t>(slots.size(), 512)), 0);
    std::copy_n(slots.begin(), std::min<std::size_t>(slots.size(), 512), data.begin() + 1);
    return encode(kLabelSendDmx, data);
}

void Parser::feed(std::span<const std::uint8_t> bytes) {
    for (const std::uint8_t b : bytes) {
        switch (state_) {
            case State::kHunt:
                if (b == kStartOfMessage) state_ = State::kLabel;
                break;
            case State::kLabel:
                current_ = {};
                current_.label = b;
                state_ = State::kLenLo;
                break;
            case State::kLenLo:
                length_ = b;
                state_ = State::kLenHi;
                break;
            case State::kLenHi:
                length_ |= static_cast<std::size_t>(b) << 8;
                if (length_ > kMaxData) {
                    ++dropped_;
                    state_ = State::kHunt;
                } else {
                    state_ = length_ == 0 ? State::kEnd : State::kData;
                }
                break;
            case State::kData:
                current_.data.push_back(b);
                if (current_.data.size() == length_) state_ = State::kEnd;
                break;
            case State::kEnd:
                if (b == kEndOfMessage) ready_.push_back(std::move(current_));
                else ++dropped_;
                state_ = State::kHunt;
                break;
        }
    }
}

std::optional<Message> Parser::next() {
    if (ready_pos_ >= ready_.size()) {
        ready_.clear();
        ready_pos_ = 0;
        return std::nullopt;
    }
    return std::move(ready_[ready_pos_++]);
}

}  // namespace facestation::drivers::enttec
