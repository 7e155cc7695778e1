// The central catalogue's migrations on a real PostgreSQL 15 server: a fresh database, a rerun (a
// no-op), concurrent first opens from several clients, a newer schema refused, and the keys that
// make uploads from many stations idempotent.
#include <cstdlib>
#include <thread>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

int count(const std::string& url, const std::string& sql) {
    pqxx::connection c(url);
    pqxx::read_transaction tx(c);
    return tx.exec1(sql)[0].as<int>();
}

ErrorCode code_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.code();
    }
    ADD_FAILURE() << "no error";
    return ErrorCode::kInternal;
}

TEST(CentralMigration, FreshDatabaseReachesTheLatestVersion) {
    fleet_test::ScratchDatabase db;
    CentralOptions options;
    options.actor = "test";
    auto central = CentralCatalogue::open(db.url(), options);
    EXPECT_EQ(central.schema_version(), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM schema_migrations"), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(),
                    "SELECT count(*) FROM audit_log WHERE station = 'central' AND action = 'schema.migrate' "
                    "AND actor = 'test'"),
              kCentralSchemaVersion);
}

TEST(CentralMigration, RerunIsANoOp) {
    fleet_test::ScratchDatabase db;
    { CentralCatalogue::open(db.url()); }
    auto again = CentralCatalogue::open(db.url());
    EXPECT_EQ(again.schema_version(), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM schema_migrations"), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM audit_log"), kCentralSchemaVersion);
}

TEST(CentralMigration, StepsApplyOneAtATimeFromAnEmptyDatabase) {
    fleet_test::ScratchDatabase db;
    CentralOptions none;
    none.schema_version = 0;
    EXPECT_EQ(CentralCatalogue::open(db.url(), none).schema_version(), 0);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM information_schema.tables WHERE table_name = 'subjects'"), 0);
    EXPECT_EQ(CentralCatalogue::open(db.url()).schema_version(), kCentralSchemaVersion);
}

// Stations and workers may all start at once on a new centre: the advisory lock makes exactly one
// of them migrate each step.
TEST(CentralMigration, ConcurrentFirstOpensMigrateOnce) {
    fleet_test::ScratchDatabase db;
    std::vector<std::thread> threads;
    std::atomic<int> failures{0};
    for (int i = 0; i < 6; ++i)
        threads.emplace_back([&] {
            try {
                CentralCatalogue::open(db.url());
            } catch (const std::exception&) {
                ++failures;
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(failures.load(), 0);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM schema_migrations"), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM audit_log WHERE action = 'schema.migrate'"), kCentralSchemaVersion);
}

TEST(CentralMigration, NewerSchemaIsRefused) {
    fleet_test::ScratchDatabase db;
    { CentralCatalogue::open(db.url()); }
    {
        pqxx::connection c(db.url());
        pqxx::work tx(c);
        tx.exec("INSERT INTO schema_migrations VALUES (99, 0, 'future')");
        tx.commit();
    }
    EXPECT_EQ(code_of([&] { CentralCatalogue::open(db.url()); }), ErrorCode::kUnsupported);
}

TEST(CentralMigration, PasswordInTheUrlIsRefusedWithoutEchoingIt) {
    for (const std::string url : {"postgresql://postgres:hunter2@127.0.0.1:1/x", "host=127.0.0.1 password=hunter2"}) {
        try {
            CentralCatalogue::open(url);
            ADD_FAILURE() << "accepted " << url;
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
            EXPECT_EQ(std::string(e.what()).find("hunter2"), std::string::npos) << e.what();
        }
    }
}

TEST(CentralMigration, NoServerIsDisconnected) {
    // Port 1 on loopback: nothing listens there.
    CentralOptions options;
    options.connect_timeout_s = 2;
    EXPECT_EQ(code_of([&] { CentralCatalogue::open("postgresql://postgres@127.0.0.1:1/postgres", options); }),
              ErrorCode::kDisconnected);
}

// Rows are keyed by (station, id): two stations' subject 1 coexist, and the same row uploaded twice
// is one row (ON CONFLICT DO NOTHING), which is what makes a resumed upload idempotent.
TEST(CentralMigration, RowsAreKeyedByStation) {
    fleet_test::ScratchDatabase db;
    { CentralCatalogue::open(db.url()); }
    pqxx::connection c(db.url());
    pqxx::work tx(c);
    const std::string insert =
        "INSERT INTO subjects(station, id, pseudonym, created_ms) VALUES ($1, 1, 'S-0001', 0) ON CONFLICT DO NOTHING";
    tx.exec_params(insert, "north");
    tx.exec_params(insert, "south");
    tx.exec_params(insert, "north");
    EXPECT_EQ(tx.exec1("SELECT count(*) FROM subjects")[0].as<int>(), 2);
    // A session must belong to a subject of its own station.
    EXPECT_THROW(tx.exec("INSERT INTO sessions(id, subject_id, station, operator, mode, state, started_ms) "
                         "VALUES (1, 1, 'east', 'op', 'kiosk', 'open', 0)"),
                 pqxx::foreign_key_violation);
}

// The centre restarted under a connected client: the handle reports kDisconnected (not a hang, not a
// crash), a new handle works once the server is back, and committed rows survived.
TEST(CentralMigration, ServerRestartIsDisconnectedThenRecovers) {
    fleet_test::ScratchDatabase db;
    auto central = CentralCatalogue::open(db.url());
    {
        pqxx::connection c(db.url());
        pqxx::work tx(c);
        tx.exec("INSERT INTO subjects(station, id, pseudonym, created_ms) VALUES ('north', 7, 'S-0007', 0)");
        tx.commit();
    }
    auto settings = fleet_test::cluster();
    const auto pg = "bash '" + settings["FACESTATION_FLEET_SCRIPTS"] + "/pg-ctl' '" + settings["FACESTATION_FLEET_DIR"] + "/pg' ";
    ASSERT_EQ(std::system((pg + "stop").c_str()), 0);
    const auto while_down = code_of([&] { central.schema_version(); });
    ASSERT_EQ(std::system((pg + "start").c_str()), 0);
    EXPECT_EQ(while_down, ErrorCode::kDisconnected);
    EXPECT_EQ(CentralCatalogue::open(db.url()).schema_version(), kCentralSchemaVersion);
    EXPECT_EQ(count(db.url(), "SELECT count(*) FROM subjects WHERE station = 'north' AND id = 7"), 1);
}

}  // namespace
}  // namespace facestation::fleet
