// Station data and the comparison of a station's catalogue with the centre, shared by the fleet tests
// that check "nothing acknowledged is lost, nothing is duplicated" (the centre check's and the
// network-namespace fault tests): synthetic subjects with raw files, and each subject table's rows
// rendered alike on both sides (blobs by their SHA-256, reals as %.17g).
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <pqxx/pqxx>
#include <string>
#include <vector>

#include "../storage/test_support.h"
#include "facestation/fleet/schema_concepts.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/sha256.h"

namespace facestation::fleet::fleet_compare {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using Rows = std::vector<std::vector<std::string>>;

inline std::string render_real(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// A station's data dir with `subjects` subjects: consent, a session, two accepted captures with a
// raw file each (`raw_bytes`), landmarks, a mesh and a displacement matrix.
inline void make_station(const fs::path& dir, const std::string& station, int subjects, std::size_t raw_bytes,
                  std::uint64_t seed) {
    Catalogue cat(dir, testing::create_options());
    for (int i = 0; i < subjects; ++i) {
        const auto s = cat.registry().add_subject({"", "Person " + std::to_string(seed + i)});
        cat.registry().record_consent(s, {"capture", "research"}, "op");
        const auto session = cat.records().open_session({s, station, "op", SessionMode::kOperator, std::nullopt});
        CaptureId first;
        for (int k = 0; k < 2; ++k) {
            const auto c =
                cat.records().add_capture(testing::synthetic_capture(session, k ? "smile" : "neutral", 1, seed * 100 + i * 2 + k, raw_bytes));
            if (k == 0) first = c;
        }
        LandmarkSet set;
        set.capture = first;
        set.author = "test";
        set.names = testing::landmark_names(8);
        set.positions = testing::random_landmarks(seed + i, 8);
        cat.records().add_landmarks(set);
        cat.records().put_mesh(first, 0, testing::grid_mesh(seed + i, 6));
        NewDisplacements d;
        d.subject = s;
        d.pose = "smile";
        d.capture = first;
        d.D = testing::random_displacements(seed + i, 200);
        cat.records().put_displacements(d);
        cat.records().set_session_state(session, SessionState::kCompleted);
    }
}

// One table's rows, rendered alike on both sides: blobs by their SHA-256, reals as %.17g.
inline Rows local_rows(const fs::path& dir, const TableConcept& t) {
    sqlite3* db = nullptr;
    sqlite3_open_v2((dir / "catalogue.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
    std::string cols;
    for (const auto& c : t.columns) cols += (cols.empty() ? "" : ", ") + std::string(c.name);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, ("SELECT " + cols + " FROM " + std::string(t.name)).c_str(), -1, &st, nullptr),
              SQLITE_OK);
    Rows rows;
    while (sqlite3_step(st) == SQLITE_ROW) {
        std::vector<std::string> row;
        for (std::size_t i = 0; i < t.columns.size(); ++i) {
            const int c = static_cast<int>(i);
            if (sqlite3_column_type(st, c) == SQLITE_NULL) {
                row.push_back("NULL");
                continue;
            }
            const auto* p = static_cast<const char*>(sqlite3_column_blob(st, c));
            const std::string bytes(p ? p : "", static_cast<std::size_t>(sqlite3_column_bytes(st, c)));
            switch (t.columns[i].type) {
                case ColumnType::kReal: row.push_back(render_real(sqlite3_column_double(st, c))); break;
                case ColumnType::kBlob: row.push_back(sha256_hex(bytes)); break;
                default: row.push_back(bytes);
            }
        }
        rows.push_back(row);
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    std::sort(rows.begin(), rows.end());
    return rows;
}

inline Rows central_rows(const std::string& url, const TableConcept& t, const std::string& station) {
    std::string cols;
    for (const auto& c : t.columns)
        cols += (cols.empty() ? "" : ", ") +
                (c.type == ColumnType::kBlob ? "encode(sha256(" + std::string(c.name) + "), 'hex')" : std::string(c.name));
    pqxx::connection conn(url);
    pqxx::read_transaction tx(conn);
    const auto result = tx.exec("SELECT " + cols + " FROM " + std::string(t.name) + " WHERE station = " + tx.quote(station));
    Rows rows;
    for (const auto& r : result) {
        std::vector<std::string> row;
        for (std::size_t i = 0; i < t.columns.size(); ++i) {
            const auto& f = r[static_cast<int>(i)];
            if (f.is_null()) row.push_back("NULL");
            else if (t.columns[i].type == ColumnType::kReal) row.push_back(render_real(f.as<double>()));
            else row.push_back(f.c_str());
        }
        rows.push_back(row);
    }
    std::sort(rows.begin(), rows.end());
    return rows;
}

// The station's tables equal the centre's rows of that station, as the sync defines them: a session's
// own station column is the fleet's name for the station at the centre; a raw file (content-addressed,
// keyed by its hash alone) is one row whichever station sent it first, so those are compared by hash,
// size and kind among all the centre's; an audit row's actor and detail travel as a role and without
// free text (fleet_sync.cpp), so the audit log is compared without those two columns.
inline void expect_identical(const fs::path& dir, const std::string& url, const std::string& station) {
    for (const auto& t : catalogue_concepts()) {
        const std::string name(t.name);
        auto local = local_rows(dir, t);
        if (name == "audit_log") {
            auto centre = central_rows(url, t, station);
            for (auto* rows : {&local, &centre})
                for (auto& row : *rows)
                    for (std::size_t i = 0; i < t.columns.size(); ++i)
                        if (t.columns[i].name == "actor" || t.columns[i].name == "detail") row[i].clear();
            std::sort(centre.begin(), centre.end());
            std::sort(local.begin(), local.end());
            EXPECT_EQ(centre, local) << name;
            continue;
        }
        if (name == "raw_files") {
            Rows centre;
            pqxx::connection c(url);
            pqxx::read_transaction tx(c);
            for (auto& row : local) {
                const auto r = tx.exec("SELECT size::text, kind FROM raw_files WHERE sha256 = " + tx.quote(row[0]));
                centre.push_back(r.empty() ? std::vector<std::string>{row[0], "missing"}
                                           : std::vector<std::string>{row[0], r[0][0].c_str(), r[0][1].c_str()});
                row = {row[0], row[1], row[2]};  // sha256, size, kind
            }
            EXPECT_EQ(centre, local) << name;
            continue;
        }
        if (name == "sessions")
            for (std::size_t i = 0; i < t.columns.size(); ++i)
                if (t.columns[i].name == kStationColumn)
                    for (auto& row : local) row[i] = station;
        std::sort(local.begin(), local.end());
        EXPECT_EQ(central_rows(url, t, station), local) << name;
        if (name == "subjects") {
            EXPECT_FALSE(local.empty());
        }
    }
}

inline std::int64_t central_count(const std::string& url, const std::string& sql) {
    pqxx::connection c(url);
    pqxx::read_transaction tx(c);
    return tx.exec1(sql)[0].as<std::int64_t>();
}

}  // namespace facestation::fleet::fleet_compare
