// `facestation devices`: the device layer from the command line. `list` shows what is attached,
// `scan` takes one complete scan through the scanner protocol (optionally with an injected fault on
// the simulated bus), `lights` sets the lamps, `camera` takes a snapshot. --sim runs everything on the
// simulated station; without it the hardware backends are used.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/drivers/device_factory.h"
#include "facestation/core/image_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace {

struct DevicesArgs {
    bool sim = false, json = false;
    double time_scale = 1.0;
    std::string out, fault, snapshot, record, replay;
    double level = 0.8, fade_s = 0.0;
    std::string mode = "fine";
    std::string source = "head";
    std::uint64_t seed = 1;
};

drivers::DeviceOptions device_options(const DevicesArgs& a) {
    if (!(a.time_scale > 0.0 && a.time_scale <= 1.0)) throw_error(ErrorCode::kInvalidArgument, "--time-scale must be in (0, 1]");
    drivers::DeviceOptions o;
    o.backend = a.sim ? drivers::Backend::kSim : drivers::Backend::kUsb;
    if (!a.replay.empty()) {
        if (a.sim) throw_error(ErrorCode::kInvalidArgument, "--replay and --sim exclude each other");
        o.backend = drivers::Backend::kReplay;
        o.replay_path = a.replay;
        o.scanner.poll_interval_ms = 0;  // a recording answers at once
    }
    if (a.sim) {
        // Host timeouts shrink with simulated time, but not below what the CPU needs per transfer;
        // the device's keep-alive timeout keeps the real firmware's margin over all of the host's
        // attempts (5 s against 4 x 1 s), so a retried request never finds the scan abandoned.
        o.scanner.transfer_timeout_ms = std::max(50, static_cast<int>(1000 * a.time_scale));
        o.scanner.poll_interval_ms = std::max(1, static_cast<int>(100 * a.time_scale));
        drivers::SimStationOptions s;
        s.time_scale = a.time_scale;
        if (a.source == "face") s.source = drivers::make_resampled_face_source(a.seed);
        else if (a.source == "physics") s.source = drivers::make_sim_scanner_source(a.seed);
        const double attempts_s = (o.scanner.retries + 1) * o.scanner.transfer_timeout_ms / 1000.0 / a.time_scale;
        s.scanner.keepalive_timeout_s = std::max(s.scanner.keepalive_timeout_s, 2.0 * attempts_s);
        o.station = drivers::make_sim_station(s);
    }
    o.record_path = a.record;
    return o;
}

void list(const DevicesArgs& a) {
    const auto devices = drivers::list_devices(device_options(a));
    if (a.json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& d : devices)
            j.push_back({{"kind", drivers::device_kind_name(d.kind)}, {"backend", drivers::backend_name(d.backend)},
                         {"name", d.name}, {"where", d.where}});
        std::cout << nlohmann::json{{"devices", j}}.dump() << std::endl;
        return;
    }
    if (devices.empty()) std::printf("no devices found%s\n", a.sim ? "" : " (try --sim)");
    for (const auto& d : devices)
        std::printf("%-8s %-6s %-40s %s\n", std::string(drivers::device_kind_name(d.kind)).c_str(),
                    std::string(drivers::backend_name(d.backend)).c_str(), d.name.c_str(), d.where.c_str());
}

void scan(const DevicesArgs& a) {
    if (a.out.empty()) throw_error(ErrorCode::kInvalidArgument, "devices scan needs --out DIR");
    const auto mode = drivers::parse_scan_mode(a.mode);
    if (!mode) throw_error(ErrorCode::kInvalidArgument, "--mode must be fine or fast");
    const auto options = device_options(a);
    if (!a.fault.empty()) {
        if (!a.sim) throw_error(ErrorCode::kInvalidArgument, "--fault needs --sim");
        const auto kind = drivers::parse_bus_fault(a.fault);
        if (!kind) throw_error(ErrorCode::kInvalidArgument, "unknown fault '" + a.fault + "'");
        // Persistent faults, so that the error surfaces; duplicates are always absorbed.
        drivers::FaultSpec spec{*kind, 5, 1000, 0.0};
        if (*kind == drivers::BusFault::kTimeout) spec.duration_s = 1000.0;
        if (*kind == drivers::BusFault::kReset || *kind == drivers::BusFault::kUnplug) spec.count = 1;
        options.station->bus->inject(spec);
    }
    auto scanner = drivers::make_range_scanner(options);
    drivers::ScannerConfig config;
    config.mode = *mode;
    progress("scanner: " + scanner->identify().model, a.json);
    scanner->configure(config);
    const auto before = scanner->stats();
    const auto t0 = std::chrono::steady_clock::now();
    const auto images = scanner->scan();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto after = scanner->stats();

    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    if (ec) throw_error(ErrorCode::kIo, "cannot create " + a.out + ": " + ec.message());
    RangeImage range{images.range.width, images.range.height, images.range.xyz, images.range.valid};
    write_range_image(std::filesystem::path(a.out) / "range.fsr", range);
    ColourImage colour{images.colour.width, images.colour.height, images.colour.rgb};
    write_png(std::filesystem::path(a.out) / "colour.png", colour);

    const auto bus = after.bus_bytes - before.bus_bytes;
    const auto payload = after.payload_bytes - before.payload_bytes;
    if (a.json) {
        std::cout << nlohmann::json{{"valid_vertices", images.range.valid_count()},
                                    {"bus_bytes", bus},
                                    {"payload_bytes", payload},
                                    {"seconds", seconds}}
                         .dump()
                  << std::endl;
    } else {
        std::printf("%s scan %d x %d: %zu valid samples; %llu payload bytes of %llu on the bus (%.2f %%), %.3f s\n",
                    a.mode.c_str(), images.range.width, images.range.height, images.range.valid_count(),
                    static_cast<unsigned long long>(payload), static_cast<unsigned long long>(bus),
                    100.0 * static_cast<double>(payload) / static_cast<double>(std::max<std::uint64_t>(bus, 1)), seconds);
        std::printf("wrote %s/range.fsr and %s/colour.png\n", a.out.c_str(), a.out.c_str());
    }
}

void lights(const DevicesArgs& a) {
    if (!(a.level >= 0.0 && a.level <= 1.0)) throw_error(ErrorCode::kInvalidArgument, "--level must be in 0..1");
    auto rig = drivers::make_light_rig(device_options(a));
    const auto info = rig->info();
    rig->set_levels(std::vector<double>(static_cast<std::size_t>(rig->channel_count()), a.level), a.fade_s);
    const auto levels = rig->levels();
    const auto health = rig->lamp_health();
    auto health_name = [](drivers::LampHealth h) {
        return h == drivers::LampHealth::kOk ? "ok" : h == drivers::LampHealth::kFailed ? "failed" : "unknown";
    };
    if (a.json) {
        nlohmann::json lamps = nlohmann::json::array();
        for (std::size_t i = 0; i < levels.size(); ++i) lamps.push_back({{"level", levels[i]}, {"health", health_name(health[i])}});
        std::cout << nlohmann::json{{"serial", info.serial}, {"firmware", info.firmware}, {"lamps", lamps}}.dump() << std::endl;
        return;
    }
    std::printf("DMX widget %s, firmware %x.%02x\n", info.serial.c_str(), info.firmware >> 8, info.firmware & 0xFF);
    for (std::size_t i = 0; i < levels.size(); ++i)
        std::printf("lamp %zu: level %.2f, %s\n", i + 1, levels[i], health_name(health[i]));
}

void camera(const DevicesArgs& a) {
    if (a.snapshot.empty()) throw_error(ErrorCode::kInvalidArgument, "devices camera needs --snapshot FILE.png");
    auto cam = drivers::make_camera(device_options(a));
    cam->start();
    const auto frame = cam->grab(2000);
    cam->stop();
    ColourImage rgb{frame.width, frame.height, frame.bgr};
    for (std::size_t i = 0; i + 2 < rgb.rgb.size(); i += 3) std::swap(rgb.rgb[i], rgb.rgb[i + 2]);
    write_png(a.snapshot, rgb);
    if (a.json) std::cout << nlohmann::json{{"snapshot", a.snapshot}, {"width", frame.width}, {"height", frame.height}}.dump() << std::endl;
    else std::printf("%s: %d x %d frame from %s\n", a.snapshot.c_str(), frame.width, frame.height, cam->name().c_str());
}

void add_devices_command(CLI::App& app, int& exit_status) {
    auto* devices = app.add_subcommand("devices", "The scanner, lamps and camera: list, scan, lights, camera (--sim: simulated)");
    devices->require_subcommand(1);
    auto args = std::make_shared<DevicesArgs>();
    auto common = [args](CLI::App* cmd) {
        cmd->add_flag("--sim", args->sim, "use the simulated station instead of hardware");
        cmd->add_option("--time-scale", args->time_scale, "simulated seconds run this much faster (0.01: 100 x)")
            ->capture_default_str();
        cmd->add_flag("--json", args->json, "print one JSON object");
        cmd->add_option("--source", args->source,
                        "what the simulated scanner and camera see: head (analytic), face (ICT model face), "
                        "physics (sim/scanner ray casting of a simulated person)")
            ->check(CLI::IsMember({"head", "face", "physics"}))
            ->capture_default_str();
        cmd->add_option("--seed", args->seed, "simulated person for --source face / physics")->capture_default_str();
    };
    auto* l = devices->add_subcommand("list", "List attached devices");
    common(l);
    l->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { list(*args); }); });

    auto* s = devices->add_subcommand("scan", "Take one complete scan through the scanner protocol");
    common(s);
    s->add_option("--out", args->out, "directory for range.fsr and colour.png")->required();
    s->add_option("--fault", args->fault, "inject a fault on the simulated bus")
        ->check(CLI::IsMember({"unplug", "stall", "timeout", "corrupt", "drop", "duplicate", "reset"}));
    s->add_option("--mode", args->mode, "fine (640 x 480) or fast (320 x 240)")->capture_default_str();
    s->add_option("--record", args->record, "also record the USB session to this file (for replay)");
    s->add_option("--replay", args->replay, "play a recorded USB session instead of talking to a scanner");
    s->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { scan(*args); }); });

    auto* li = devices->add_subcommand("lights", "Set every lamp to a level and report lamp health");
    common(li);
    li->add_option("--level", args->level, "0..1")->capture_default_str();
    li->add_option("--fade", args->fade_s, "fade time, seconds")->capture_default_str();
    li->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { lights(*args); }); });

    auto* c = devices->add_subcommand("camera", "Grab one camera frame into a PNG");
    common(c);
    c->add_option("--snapshot", args->snapshot, "PNG to write")->required();
    c->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { camera(*args); }); });
}

const bool kRegistered = register_command(add_devices_command);

}  // namespace

}  // namespace facestation::ui
