// The range scanner as the rest of the station sees it: identify, configure, scan,
// follow progress, fetch the images, abort. Backends: the USB host driver (usb_range_scanner.h) over a
// real libusb transport or the simulated bus, and its replay (session_record.h); chosen at run time by
// device_factory.h.
//
// Failures are facestation::Error: kNotFound (no scanner attached), kDisconnected (unplugged, possibly
// mid-scan; recoverable: the next call re-opens), kTimeout (no answer within the transfer timeout after
// the retries; recoverable), kProtocol (corrupt or unexpected packets that retries did not cure),
// kDevice (endpoint stall that clearing did not cure, the scanner reset itself, a device fault),
// kInvalidArgument (a configuration the scanner rejects), kCancelled (abort() during fetch()).
// A scan that did not complete never yields data: fetch() either returns a whole, checked scan or throws.
//
// Threads: one thread drives a scanner; abort() alone may be called from another thread.
#pragma once

#include <cstdint>
#include <functional>

#include "facestation/drivers/scan_images.h"

namespace facestation::drivers {

enum class ScannerState : std::uint8_t { kIdle = 0, kScanning = 1, kReady = 2, kAborted = 3 };

struct ScanProgress {
    ScannerState state = ScannerState::kIdle;
    double sweep_fraction = 0.0;     // 0..1 of the laser sweep
    double transfer_fraction = 0.0;  // 0..1 of the scan data moved to the host
};

struct ScannerStatus {
    bool connected = false;
    ScannerState state = ScannerState::kIdle;
    std::uint32_t boot_id = 0;  // changes when the scanner's firmware restarts
};

// Byte counts of the data path, for the payload / bus ratio and for tests of the recovery paths.
struct TransferStats {
    std::uint64_t bus_bytes = 0;          // every byte of every bulk transfer, both directions
    std::uint64_t payload_bytes = 0;      // image bytes of completed scans
    std::uint64_t packets_sent = 0;
    std::uint64_t packets_received = 0;
    std::uint64_t retries = 0;            // requests sent again (timeout, CRC error, stall)
    std::uint64_t chunk_resumes = 0;      // scan-data chunks fetched again after a failure
    std::uint64_t stale_packets = 0;      // duplicates and late answers, dropped by sequence number
    std::uint64_t corrupt_packets = 0;    // failed the packet CRC or the chunk CRC
    std::uint64_t stalls_cleared = 0;
    std::uint64_t reopens = 0;            // sessions re-established (after unplug, reset, timeouts)
};

class RangeScanner {
public:
    virtual ~RangeScanner() = default;

    virtual ScannerIdentity identify() = 0;
    virtual ScannerConfig configuration() = 0;
    // Throws kInvalidArgument for values out of range (laser power, focus distance).
    virtual void configure(const ScannerConfig& config) = 0;
    // Starts the laser sweep and returns at once.
    virtual void start_scan() = 0;
    // Asks the scanner how far the sweep is (also serves as the keep-alive while waiting).
    virtual ScanProgress progress() = 0;
    // Waits for the sweep to end, moves the data (resuming from the last good chunk after a bad
    // one) and returns the checked scan. Throws as above; never returns partial data.
    virtual ScanImages fetch() = 0;
    // Stops a running sweep or fetch. From any thread; a fetch() in progress throws kCancelled.
    virtual void abort() = 0;
    virtual ScannerStatus status() = 0;
    virtual TransferStats stats() const = 0;

    // start_scan() + fetch().
    ScanImages scan() {
        start_scan();
        return fetch();
    }
};

}  // namespace facestation::drivers
