// The host side of the scanner protocol: a RangeScanner over any UsbTransport (libusb or the
// simulated bus). Every request carries a new sequence number; answers with another number
// (duplicates, late answers to a retried request) are dropped. A request that times out, stalls or
// comes back corrupt is sent again up to `retries` times; a scan-data chunk that fails its CRC is
// fetched again (resume from the last good chunk). When the device vanished, restarted or stopped
// answering, the next call re-opens the transport, drains stale data and says HELLO again.
#pragma once

#include <memory>

#include "facestation/drivers/range_scanner.h"
#include "facestation/drivers/usb_transport.h"

namespace facestation::drivers {

struct UsbScannerOptions {
    int transfer_timeout_ms = 1000;   // per bulk transfer
    int retries = 3;                  // extra attempts per request
    int poll_interval_ms = 100;       // status polls while the sweep runs (also the keep-alive)
    double sweep_timeout_s = 10.0;    // the sweep must end within this
    // After this long without an answer, the next call first checks the session with KEEP_ALIVE; a
    // scanner that restarted while idle (nothing lost) is greeted again without an error.
    double keepalive_probe_s = 2.0;
};

// Takes ownership of `transport` (which need not be open yet). Throws nothing until first used.
std::unique_ptr<RangeScanner> make_usb_range_scanner(std::unique_ptr<UsbTransport> transport,
                                                     const UsbScannerOptions& options = {});

}  // namespace facestation::drivers
