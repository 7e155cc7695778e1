// Record and replay of a scanner session, at the transport level: the recording
// decorator wraps any UsbTransport and writes every bulk transfer (direction, outcome, bytes) to a
// file; the replay transport answers the host's requests from such a file, so a session captured on
// real hardware drives the very same host protocol code in a test (make_range_scanner with the
// `replay` backend).
//
// Replay matches requests by opcode in recorded order. Status polls and keep-alives depend on timing,
// so the host may send more or fewer of them than were recorded: extra ones get the latest recorded
// answer, missing ones are skipped. Answers get the sequence number of the host's request (and a
// fresh CRC). Any other divergence fails the transfer (kError, "replay diverged ..."), which the host
// reports as Error(kIo).
//
// File format (little-endian): "FSUSBREC" then records {u8 direction (1 out, 2 in), u8 TransferStatus,
// u32 length, bytes}.
#pragma once

#include <memory>
#include <string>

#include "facestation/drivers/usb_transport.h"

namespace facestation::drivers {

// Throws Error(kIo) if `path` cannot be created. The file is complete once the transport is destroyed.
std::unique_ptr<UsbTransport> make_recording_transport(std::unique_ptr<UsbTransport> inner, const std::string& path);

// Throws Error(kNotFound) if `path` does not exist, Error(kCorrupt) if it is not a recording.
std::unique_ptr<UsbTransport> make_replay_transport(const std::string& path);

}  // namespace facestation::drivers
