// `facestation catalogue`: the station's catalogue from the command line: init, info, subjects,
// show, export, import, erase, check, gc and backup, each on --data DIR (default: $FACESTATION_DATA,
// then the per-user data directory); `check --central URL` checks the fleet's central catalogue
// instead. Thin: parse, call storage, print (STYLE.md section 10).
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <memory>

#include "facestation/capture/station.h"
#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/data_dir.h"
#include "facestation/storage/subject_archive.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace {

using nlohmann::json;
namespace st = facestation::storage;

struct CatalogueArgs {
    std::string data;
    bool json = false;
    std::string subject, folder, file, search;
    int limit = -1;
    bool yes = false, quick = false;
    std::string central, store, bucket = "facestation";  // check --central
    std::vector<std::string> secrets;
};

std::filesystem::path data_dir(const CatalogueArgs& a) {
    return a.data.empty() ? st::default_data_dir() : std::filesystem::path(a.data);
}

st::Catalogue open(const CatalogueArgs& a, bool read_only = false) {
    st::CatalogueOptions options;
    options.read_only = read_only;
    if (const char* user = std::getenv("USER"); user && *user) options.actor = user;
    return st::Catalogue(data_dir(a), options);
}

// DATA/sim-truth/<pseudonym>/, where `enrol --sim` keeps the simulated person's truth records.
void remove_truth_folder(const std::filesystem::path& data, const std::string& pseudonym) {
    if (pseudonym.empty() || pseudonym.find('/') != std::string::npos || pseudonym == "." || pseudonym == "..") return;
    std::error_code ec;
    std::filesystem::remove_all(data / "sim-truth" / pseudonym, ec);
    if (ec) throw_error(ErrorCode::kIo, "cannot remove " + (data / "sim-truth" / pseudonym).string() + ": " + ec.message());
}

std::string iso_time(st::TimeMs ms) {
    const std::time_t t = static_cast<std::time_t>(ms / 1000);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

json subject_json(const st::Subject& s) {
    json j{{"id", s.id.value}, {"pseudonym", s.pseudonym}, {"created", iso_time(s.created_ms)}};
    j["display_name"] = s.display_name ? json(*s.display_name) : json(nullptr);
    return j;
}

void print(const CatalogueArgs& a, const json& j, const std::function<void()>& human) {
    if (a.json)
        std::cout << j.dump() << std::endl;
    else
        human();
}

int run_init(const CatalogueArgs& a) {
    st::CatalogueOptions options;
    options.create = true;
    const st::Catalogue c(data_dir(a), options);
    print(a, {{"data_dir", c.data_dir().string()}, {"schema_version", c.schema_version()}},
          [&] { std::printf("catalogue ready in %s (schema %d)\n", c.data_dir().c_str(), c.schema_version()); });
    return 0;
}

int run_info(const CatalogueArgs& a) {
    const auto i = open(a).info();
    const json j{{"data_dir", i.data_dir.string()},
                 {"schema_version", i.schema_version},
                 {"subjects", i.subjects},
                 {"sessions", i.sessions},
                 {"captures", i.captures},
                 {"landmark_sets", i.landmark_sets},
                 {"meshes", i.meshes},
                 {"displacements", i.displacements},
                 {"models", i.models},
                 {"jobs_queued", i.jobs_queued},
                 {"raw_files", i.raw_files},
                 {"audit_entries", i.audit_entries},
                 {"database_bytes", i.database_bytes},
                 {"file_store_bytes", i.file_store_bytes}};
    print(a, j, [&] {
        std::printf("data directory  %s\nschema version  %d\n", i.data_dir.c_str(), i.schema_version);
        std::printf(
            "subjects %lld, sessions %lld, captures %lld, landmark sets %lld, meshes %lld, "
            "displacement matrices %lld, models %lld, queued jobs %lld, raw files %lld\n",
            static_cast<long long>(i.subjects), static_cast<long long>(i.sessions), static_cast<long long>(i.captures),
            static_cast<long long>(i.landmark_sets), static_cast<long long>(i.meshes),
            static_cast<long long>(i.displacements), static_cast<long long>(i.models),
            static_cast<long long>(i.jobs_queued), static_cast<long long>(i.raw_files));
        std::printf("database %.1f MB, file store %.1f MB\n", static_cast<double>(i.database_bytes) / 1e6,
                    static_cast<double>(i.file_store_bytes) / 1e6);
    });
    return 0;
}

int run_subjects(const CatalogueArgs& a) {
    const auto c = open(a);
    const auto list = c.registry().subjects({a.search, a.limit, 0});
    json arr = json::array();
    for (const auto& s : list) arr.push_back(subject_json(s));
    print(a, {{"subjects", arr}}, [&] {
        for (const auto& s : list)
            std::printf("%6lld  %-12s  %s  %s\n", static_cast<long long>(s.id.value), s.pseudonym.c_str(),
                        iso_time(s.created_ms).c_str(), s.display_name.value_or("").c_str());
        std::printf("%zu subject%s\n", list.size(), list.size() == 1 ? "" : "s");
    });
    return 0;
}

int run_show(const CatalogueArgs& a) {
    const auto c = open(a);
    const auto s = c.registry().resolve_subject(a.subject);
    json j = subject_json(s);
    json consents = json::array();
    for (const auto& r : c.registry().consents(s.id)) {
        json cj{{"id", r.id.value},
                {"purposes", r.purposes},
                {"given", iso_time(r.given_ms)},
                {"operator", r.operator_name}};
        cj["withdrawn"] = r.withdrawn_ms ? json(iso_time(*r.withdrawn_ms)) : json(nullptr);
        consents.push_back(cj);
    }
    json sessions = json::array();
    for (const auto& ss : c.records().sessions(s.id)) {
        json captures = json::array();
        for (const auto& cap : c.records().captures(ss.id))
            captures.push_back({{"id", cap.id.value},
                                {"pose", cap.pose},
                                {"attempt", cap.attempt},
                                {"captured", iso_time(cap.captured_ms)},
                                {"verdict", st::to_string(cap.verdict)},
                                {"verdict_reason", cap.verdict_reason},
                                {"quality", cap.quality},
                                {"files", cap.files.size()},
                                {"landmark_sets", c.records().landmarks(cap.id).size()},
                                {"mesh_levels", c.records().mesh_levels(cap.id)}});
        sessions.push_back({{"id", ss.id.value},
                            {"station", ss.station},
                            {"operator", ss.operator_name},
                            {"mode", st::to_string(ss.mode)},
                            {"state", st::to_string(ss.state)},
                            {"started", iso_time(ss.started_ms)},
                            {"captures", captures}});
    }
    json displacements = json::array();
    for (const auto& d : c.records().displacements(s.id))
        displacements.push_back({{"pose", d.pose},
                                 {"rows", d.D.rows()},
                                 {"provenance", st::to_string(d.provenance)},
                                 {"provenance_detail", d.provenance_detail}});
    j["consents"] = consents;
    j["sessions"] = sessions;
    j["displacements"] = displacements;
    print(a, j, [&] {
        std::printf("subject %lld  %s  created %s%s\n", static_cast<long long>(s.id.value), s.pseudonym.c_str(),
                    iso_time(s.created_ms).c_str(), s.display_name ? ("  " + *s.display_name).c_str() : "");
        for (const auto& r : consents)
            std::printf("  consent %s by %s on %s%s\n", r["purposes"].dump().c_str(),
                        r["operator"].get<std::string>().c_str(), r["given"].get<std::string>().c_str(),
                        r["withdrawn"].is_null() ? "" : " (withdrawn)");
        for (const auto& ss : sessions) {
            std::printf("  session %lld at %s (%s, %s)\n", ss["id"].get<long long>(),
                        ss["station"].get<std::string>().c_str(), ss["mode"].get<std::string>().c_str(),
                        ss["state"].get<std::string>().c_str());
            for (const auto& cap : ss["captures"])
                std::printf("    capture %lld  %-10s attempt %d  %-8s %zu files, %zu landmark sets, mesh levels %s\n",
                            cap["id"].get<long long>(), cap["pose"].get<std::string>().c_str(),
                            cap["attempt"].get<int>(), cap["verdict"].get<std::string>().c_str(),
                            cap["files"].get<std::size_t>(), cap["landmark_sets"].get<std::size_t>(),
                            cap["mesh_levels"].dump().c_str());
        }
        for (const auto& d : displacements) {
            // The folds the processing measured (provenance detail of an own matrix): filled, then raw.
            std::string folds;
            const auto detail = json::parse(d["provenance_detail"].get<std::string>(), nullptr, false);
            const auto count = [&](const char* key) -> std::string {
                if (!detail.is_object() || !detail.contains(key) || !detail[key].is_object() || !detail[key].contains("folded")) return "";
                const auto& q = detail[key];
                std::string out = std::to_string(q["folded"].get<int>());
                if (q.contains("per_region") && q["per_region"].is_object() && !q["per_region"].empty()) {
                    std::string regions;
                    for (const auto& [region, r] : q["per_region"].items())
                        if (r.value("folded", 0) > 0) regions += (regions.empty() ? "" : ", ") + region + " " + std::to_string(r["folded"].get<int>());
                    if (!regions.empty()) out += " (" + regions + ")";
                }
                return out;
            };
            if (const std::string f = count("mesh_quality"); !f.empty()) {
                folds = ", folded triangles " + f;
                if (const std::string raw = count("raw_mesh_quality"); !raw.empty()) folds += ", raw " + raw;
            }
            std::printf("  displacements %-10s %lld x 3 (%s%s)\n", d["pose"].get<std::string>().c_str(), d["rows"].get<long long>(),
                        d["provenance"].get<std::string>().c_str(), folds.c_str());
        }
    });
    return 0;
}

int run_export(const CatalogueArgs& a) {
    const auto c = open(a);
    const auto s = c.registry().resolve_subject(a.subject);
    const auto r = st::export_subject(c, s.id, a.folder);
    print(a, {{"subject", s.pseudonym}, {"folder", a.folder}, {"files", r.files}, {"bytes", r.bytes}}, [&] {
        std::printf("exported %s to %s: %lld files, %.1f MB\n", s.pseudonym.c_str(), a.folder.c_str(),
                    static_cast<long long>(r.files), static_cast<double>(r.bytes) / 1e6);
    });
    return 0;
}

int run_import(const CatalogueArgs& a) {
    auto c = open(a);
    const auto id = st::import_subject(c, a.folder);
    const auto s = c.registry().subject(id);
    print(a, {{"subject", subject_json(s)}},
          [&] { std::printf("imported %s as subject %lld\n", s.pseudonym.c_str(), static_cast<long long>(id.value)); });
    return 0;
}

int run_erase(const CatalogueArgs& a) {
    if (!a.yes) throw_error(ErrorCode::kInvalidArgument, "erasure cannot be undone: pass --yes to erase " + a.subject);
    auto c = open(a);
    std::optional<st::Subject> s;
    try {
        s = c.registry().resolve_subject(a.subject);
    } catch (const Error& e) {
        // Run again after a busy checkpoint: the subject is gone, the erasure is finished now.
        if (e.code() != ErrorCode::kNotFound || !c.maintenance().finish_erasure()) throw;
        remove_truth_folder(c.data_dir(), a.subject);
        print(a, {{"finished_erasure", true}}, [&] { std::printf("no subject %s; finished the erasure left unfinished\n", a.subject.c_str()); });
        return 0;
    }
    // The simulator's truth records name the person: they go with the subject.
    remove_truth_folder(c.data_dir(), s->pseudonym);
    const auto r = c.maintenance().erase_subject(s->id);
    print(a,
          {{"erased", s->id.value},
           {"captures", r.captures},
           {"files", r.files},
           {"displacements", r.displacements},
           {"models_marked_stale", r.models_marked_stale}},
          [&] {
              std::printf(
                  "erased subject %lld: %lld captures, %lld files, %lld displacement matrices; %lld models "
                  "marked stale\n",
                  static_cast<long long>(s->id.value), static_cast<long long>(r.captures),
                  static_cast<long long>(r.files), static_cast<long long>(r.displacements),
                  static_cast<long long>(r.models_marked_stale));
          });
    return 0;
}

int run_central_check(const CatalogueArgs& a) {
    fleet::apply_fleet_secrets(a.secrets);  // the same files and rules as a station's `fleet` commands
    fleet::CentralOptions options;
    options.actor = "check";
    options.schema_version = 0;  // look at the schema as it is: never migrate it
    auto centre = fleet::CentralCatalogue::open(a.central, options);
    std::optional<fleet::ObjectStore> store;
    if (!a.store.empty()) {
        fleet::ObjectStoreConfig config;
        config.endpoint = a.store;
        config.bucket = a.bucket;
        config.credentials = fleet::s3_credentials_from();
        store.emplace(config);
    }
    fleet::CentralCheckOptions check;
    check.store = store ? &*store : nullptr;
    check.verify_hashes = !a.quick;
    check.progress = [&](const std::string& line) {
        if (!a.json) std::fprintf(stderr, "%s\n", line.c_str());
    };
    const auto r = centre.check(check);
    json j{{"ok", r.ok()},
           {"errors", r.errors},
           {"schema_version", r.schema_version},
           {"rows", r.rows},
           {"references_checked", r.references_checked},
           {"objects_checked", r.objects_checked},
           {"objects_verified", r.objects_verified},
           {"tombstones_checked", r.tombstones_checked},
           {"unreferenced_raw_files", r.unreferenced_raw_files},
           {"result_objects_checked", r.result_objects_checked},
           {"stray_objects", r.stray_objects},
           {"first_stray_object", r.first_stray_object}};
    const std::string problem = r.ok() ? ""
                                       : "central catalogue check found " + std::to_string(r.errors.size()) +
                                             " problem(s), the first: " + r.errors.front();
    if (!r.ok()) j["error"] = {{"code", error_code_name(ErrorCode::kCorrupt)}, {"message", problem}};
    print(a, j, [&] {
        for (const auto& e : r.errors) std::printf("error: %s\n", e.c_str());
        std::printf("%s: schema step %d, %lld rows, %lld references, %lld tombstones, %lld objects (%lld verified)%s\n",
                    r.ok() ? "ok" : "DAMAGED", r.schema_version, static_cast<long long>(r.rows),
                    static_cast<long long>(r.references_checked), static_cast<long long>(r.tombstones_checked),
                    static_cast<long long>(r.objects_checked), static_cast<long long>(r.objects_verified),
                    store ? "" : " (no --store: objects not looked at)");
        if (r.stray_objects > 0)
            std::printf("note: %lld object(s) in the store that no row names (an upload in progress, or left by an "
                        "interrupted erasure), e.g. %s\n",
                        static_cast<long long>(r.stray_objects), r.first_stray_object.c_str());
    });
    if (r.ok()) return 0;
    if (!a.json) std::cerr << "facestation: corrupt: " << problem << std::endl;
    return exit_status(ErrorCode::kCorrupt);
}

int run_check(const CatalogueArgs& a) {
    if (!a.central.empty()) return run_central_check(a);
    if (!a.store.empty() || !a.secrets.empty())
        throw_error(ErrorCode::kInvalidArgument, "--store and --secrets go with --central");
    // Read-only: a check never creates, migrates or writes the catalogue it looks at.
    const auto c = open(a, true);
    const auto r = c.maintenance().check(!a.quick, capture::acknowledged_captures(c.data_dir()));
    json stranded = json::array(), open_sessions = json::array();
    for (const auto& s : r.stranded_subjects) stranded.push_back(s.value);
    for (const auto& s : r.open_sessions) open_sessions.push_back(s.value);
    json j{{"ok", r.ok()},
           {"errors", r.errors},
           {"orphan_files", r.orphan_files},
           {"stray_files", r.stray_files},
           {"files_verified", r.files_verified},
           {"blobs_verified", r.blobs_verified},
           {"stranded_subjects", stranded},
           {"open_sessions", open_sessions},
           {"temporary_files", r.temporary_files}};
    const std::string problem = r.ok() ? ""
                                       : "catalogue check found " + std::to_string(r.errors.size()) +
                                             " problem(s), the first: " + r.errors.front();
    // A damaged catalogue is a report, not a failure to run: one JSON object with the error in it,
    // or the report and then the usual one-line error; the exit status is corrupt's either way.
    if (!r.ok()) j["error"] = {{"code", error_code_name(ErrorCode::kCorrupt)}, {"message", problem}};
    print(a, j, [&] {
        for (const auto& e : r.errors) std::printf("error: %s\n", e.c_str());
        for (const auto& s : r.stranded_subjects)
            std::printf("note: subject %lld has neither consent nor a session (an enrolment stopped as it began)\n", static_cast<long long>(s.value));
        for (const auto& s : r.open_sessions)
            std::printf("note: session %lld is still open (an enrolment in progress, or one that stopped)\n", static_cast<long long>(s.value));
        for (const auto& t : r.temporary_files) std::printf("note: temporary file %s left by an interrupted write\n", t.c_str());
        std::printf("%s: %lld files and %lld blobs verified, %zu orphan files, %zu stray files%s\n",
                    r.ok() ? "ok" : "DAMAGED", static_cast<long long>(r.files_verified),
                    static_cast<long long>(r.blobs_verified), r.orphan_files.size(), r.stray_files.size(),
                    r.orphan_files.empty() && r.stray_files.empty() ? "" : " (run `catalogue gc`)");
    });
    if (r.ok()) return 0;
    if (!a.json) std::cerr << "facestation: corrupt: " << problem << std::endl;
    return exit_status(ErrorCode::kCorrupt);
}

int run_gc(const CatalogueArgs& a) {
    auto c = open(a);
    st::GarbageOptions options;
    options.expected_captures = capture::acknowledged_captures(c.data_dir());
    const auto r = c.maintenance().collect_garbage(options);
    print(a,
          {{"files_removed", r.files_removed},
           {"bytes_removed", r.bytes_removed},
           {"rows_removed", r.rows_removed},
           {"quarantine", r.quarantine.string()},
           {"quarantine_days", st::kQuarantineDays},
           {"quarantine_purged", r.quarantine_purged}},
          [&] {
              std::printf("removed %lld files (%.1f MB) and %lld rows\n", static_cast<long long>(r.files_removed),
                          static_cast<double>(r.bytes_removed) / 1e6, static_cast<long long>(r.rows_removed));
              if (!r.quarantine.empty())
                  std::printf("the files are in %s for %lld days (move them back into files/ to undo)\n", r.quarantine.c_str(),
                              static_cast<long long>(st::kQuarantineDays));
          });
    return 0;
}

int run_jobs(const CatalogueArgs& a) {
    const auto c = open(a, true);
    json jobs = json::array();
    for (const auto& j : c.job_queue().jobs()) {
        json row{{"id", j.id.value}, {"kind", j.kind}, {"state", std::string(st::to_string(j.state))}, {"attempts", j.attempts}, {"error", j.last_error}};
        if (j.subject) row["subject"] = j.subject->value;
        if (j.worker_pid) row["worker_pid"] = *j.worker_pid;
        jobs.push_back(row);
    }
    print(a, {{"jobs", jobs}}, [&] {
        for (const auto& j : jobs)
            std::printf("job %lld  %s  subject %s  %s  attempts %d%s%s\n", static_cast<long long>(j["id"].get<std::int64_t>()),
                        j["kind"].get<std::string>().c_str(), j.contains("subject") ? j["subject"].dump().c_str() : "-",
                        j["state"].get<std::string>().c_str(), j["attempts"].get<int>(), j["error"].get<std::string>().empty() ? "" : "  ",
                        j["error"].get<std::string>().c_str());
    });
    return 0;
}

int run_backup(const CatalogueArgs& a) {
    const auto c = open(a);
    c.maintenance().backup(a.file);
    print(a, {{"backup", a.file}, {"files", (c.data_dir() / "files").string()}}, [&] {
        std::printf("backed up the catalogue to %s; copy %s as well for the raw files\n", a.file.c_str(),
                    (c.data_dir() / "files").c_str());
    });
    return 0;
}

void add_catalogue_command(CLI::App& app, int& exit_status) {
    auto* cmd = app.add_subcommand("catalogue", "The station's catalogue of subjects, consent, captures and matrices");
    cmd->require_subcommand(1);
    struct Spec {
        const char* name;
        const char* help;
        int (*run)(const CatalogueArgs&);
        bool subject, folder, file;
    };
    const Spec specs[] = {
        {"init", "Create an empty catalogue in the data directory (or upgrade an older one)", run_init, false, false,
         false},
        {"info", "Counts and sizes of the catalogue", run_info, false, false, false},
        {"subjects", "List subjects (--search TEXT in pseudonym or display name)", run_subjects, false, false, false},
        {"show", "Show one subject: consent, sessions, captures, matrices", run_show, true, false, false},
        {"export", "Export one subject to a folder (PLY, PNG, JSON, manifest with checksums)", run_export, true, true,
         false},
        {"import", "Import a subject folder written by export", run_import, false, true, false},
        {"erase", "Erase one subject and every trace of it (needs --yes)", run_erase, true, false, false},
        {"check",
         "Integrity check: database, foreign keys, blobs, file checksums, orphans (--central: the fleet's centre)",
         run_check, false, false, false},
        {"gc", "Remove files and rows nothing references (into DATA/quarantine for a week; refused while the catalogue looks damaged)", run_gc, false, false, false},
        {"jobs", "List the processing jobs: state, attempts, last error", run_jobs, false, false, false},
        {"backup", "Online backup of the database to FILE (SQLite backup API)", run_backup, false, false, true},
    };
    for (const Spec& spec : specs) {
        auto args = std::make_shared<CatalogueArgs>();
        auto* sub = cmd->add_subcommand(spec.name, spec.help);
        sub->add_option(
            "--data", args->data,
            "data directory (default: $FACESTATION_DATA, $XDG_DATA_HOME/facestation, ~/.local/share/facestation)");
        sub->add_flag("--json", args->json, "print one JSON object");
        if (spec.subject) sub->add_option("ID", args->subject, "subject pseudonym or numeric id")->required();
        if (spec.folder) sub->add_option("DIR", args->folder, "folder")->required();
        if (spec.file) sub->add_option("FILE", args->file, "destination file (must not exist)")->required();
        if (std::string(spec.name) == "subjects") {
            sub->add_option("--search", args->search, "substring of the pseudonym or display name");
            sub->add_option("--limit", args->limit, "at most this many");
        }
        if (std::string(spec.name) == "erase") sub->add_flag("--yes", args->yes, "confirm the erasure");
        if (std::string(spec.name) == "check") {
            sub->add_flag("--quick", args->quick, "skip file and blob checksums (with --central: read no object back)");
            sub->add_option("--central", args->central,
                            "check the fleet's central catalogue at this PostgreSQL URL (no password in it) instead");
            sub->add_option("--secrets", args->secrets,
                            "KEY=VALUE file with PGPASSFILE/PGPASSWORD and the S3 keys (repeatable)");
            sub->add_option("--store", args->store,
                            "with --central: the object store (http://HOST:PORT); every raw file's object is checked");
            sub->add_option("--bucket", args->bucket, "with --store: the bucket (default facestation)");
        }
        auto run = spec.run;
        sub->callback([args, run, &exit_status] {
            int status = 0;
            exit_status = run_reporting_errors(args->json, [&] { status = run(*args); });
            if (exit_status == 0) exit_status = status;
        });
    }
}
const bool kRegistered = register_command(add_catalogue_command);

}  // namespace

}  // namespace facestation::ui
