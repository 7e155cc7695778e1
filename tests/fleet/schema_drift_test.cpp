// The station's SQLite schema and the central PostgreSQL schema against the one description of the
// catalogue's concepts (schema_concepts.h), and against each other, read from live databases: a
// column added to one catalogue and not to the description or to the other fails here.
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/schema_concepts.h"
#include "facestation/storage/catalogue.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;

namespace fs = std::filesystem;

// The live SQLite schema of a fresh station catalogue, in central_catalogue.h's terms (a column is
// NOT NULL when declared so or when part of the primary key, which SQLite enforces either way for
// these tables).
std::vector<LiveTable> station_schema() {
    const auto dir = fs::temp_directory_path() / ("fleet-drift-" + std::to_string(getpid()));
    fs::remove_all(dir);
    {
        CatalogueOptions options;
        options.create = true;
        Catalogue catalogue(dir, options);
    }
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open_v2((dir / "catalogue.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    std::vector<LiveTable> tables;
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, "SELECT name FROM sqlite_master WHERE type='table' AND name NOT LIKE 'sqlite_%' ORDER BY name",
                       -1, &st, nullptr);
    while (sqlite3_step(st) == SQLITE_ROW) tables.push_back({reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), {}});
    sqlite3_finalize(st);
    for (auto& table : tables) {
        sqlite3_prepare_v2(db, ("PRAGMA table_info(" + table.name + ")").c_str(), -1, &st, nullptr);
        while (sqlite3_step(st) == SQLITE_ROW) {
            const bool not_null = sqlite3_column_int(st, 3) != 0 || sqlite3_column_int(st, 5) != 0;
            table.columns.push_back({reinterpret_cast<const char*>(sqlite3_column_text(st, 1)),
                                     reinterpret_cast<const char*>(sqlite3_column_text(st, 2)), !not_null});
        }
        sqlite3_finalize(st);
    }
    sqlite3_close(db);
    fs::remove_all(dir);
    return tables;
}

using TypeName = std::string_view (*)(ColumnType);

// Every difference between a live schema and the concepts, as readable lines. `station_column`: the
// central schema, where every table also has `station` (text, NOT NULL).
std::vector<std::string> differences(const std::vector<LiveTable>& live, TypeName type_name, bool station_column) {
    std::vector<std::string> out;
    std::set<std::string> concept_names, live_names;
    for (const auto& table : catalogue_concepts()) concept_names.insert(std::string(table.name));
    // fleet_* tables are fleet bookkeeping (the station's outbox, the centre's tombstones), not catalogue
    // concepts: each side has its own, and the sync tests cover them.
    for (const auto& table : live)
        if (table.name.rfind("fleet_", 0) != 0) live_names.insert(table.name);
    for (const auto& name : concept_names)
        if (!live_names.count(name)) out.push_back("table " + name + " is missing");
    for (const auto& name : live_names)
        if (!concept_names.count(name)) out.push_back("table " + name + " is not in schema_concepts");
    for (const auto& table : catalogue_concepts()) {
        const auto found = std::find_if(live.begin(), live.end(), [&](const LiveTable& t) { return t.name == table.name; });
        if (found == live.end()) continue;
        std::vector<LiveColumn> columns = found->columns;
        const bool concept_has_station = std::any_of(table.columns.begin(), table.columns.end(),
                                                     [](const ColumnConcept& c) { return c.name == kStationColumn; });
        if (station_column && !concept_has_station) {
            const auto station = std::find_if(columns.begin(), columns.end(),
                                              [](const LiveColumn& c) { return c.name == kStationColumn; });
            if (station == columns.end())
                out.push_back(std::string(table.name) + ": no station column");
            else {
                if (station->type != "text" || station->nullable)
                    out.push_back(std::string(table.name) + ".station is not text NOT NULL");
                columns.erase(station);
            }
        }
        const auto n = std::max(columns.size(), table.columns.size());
        for (std::size_t i = 0; i < n; ++i) {
            const std::string where = std::string(table.name) + " column " + std::to_string(i + 1) + ": ";
            if (i >= columns.size()) {
                out.push_back(where + std::string(table.columns[i].name) + " is missing");
                continue;
            }
            if (i >= table.columns.size()) {
                out.push_back(where + columns[i].name + " is not in schema_concepts");
                continue;
            }
            const auto& want = table.columns[i];
            const auto& got = columns[i];
            if (got.name != want.name) out.push_back(where + got.name + " where " + std::string(want.name) + " was expected");
            if (got.type != type_name(want.type))
                out.push_back(where + got.name + " has type " + got.type + ", not " + std::string(type_name(want.type)));
            if (got.nullable != want.nullable)
                out.push_back(where + got.name + (got.nullable ? " may be NULL" : " is NOT NULL") + ", unlike schema_concepts");
        }
    }
    return out;
}

std::string joined(const std::vector<std::string>& lines) {
    std::string out;
    for (const auto& line : lines) out += line + "\n";
    return out;
}

TEST(SchemaDrift, StationSchemaIsTheConcepts) {
    const auto diff = differences(station_schema(), sqlite_type_name, false);
    EXPECT_TRUE(diff.empty()) << joined(diff);
}

TEST(SchemaDrift, CentralSchemaIsTheConceptsWithStation) {
    fleet_test::ScratchDatabase db;
    auto central = CentralCatalogue::open(db.url());
    const auto diff = differences(central.describe_schema(), postgres_type_name, true);
    EXPECT_TRUE(diff.empty()) << joined(diff);
}

// A live schema without its fleet_* bookkeeping tables (see differences()).
std::vector<LiveTable> without_fleet_tables(std::vector<LiveTable> tables) {
    std::erase_if(tables, [](const LiveTable& t) { return t.name.rfind("fleet_", 0) == 0; });
    return tables;
}

// The two live schemas against each other, column by column, through the type mapping.
TEST(SchemaDrift, StationAndCentralSchemasAgree) {
    fleet_test::ScratchDatabase db;
    auto central_tables = without_fleet_tables(CentralCatalogue::open(db.url()).describe_schema());
    const auto station_tables = without_fleet_tables(station_schema());
    ASSERT_EQ(central_tables.size(), station_tables.size());
    const std::map<std::string, std::string> mapping = {
        {"INTEGER", "bigint"}, {"REAL", "double precision"}, {"TEXT", "text"}, {"BLOB", "bytea"}};
    for (const auto& station : station_tables) {
        const auto central = std::find_if(central_tables.begin(), central_tables.end(),
                                          [&](const LiveTable& t) { return t.name == station.name; });
        ASSERT_NE(central, central_tables.end()) << station.name;
        std::vector<LiveColumn> central_columns;
        const bool station_has_station = std::any_of(station.columns.begin(), station.columns.end(),
                                                     [](const LiveColumn& c) { return c.name == kStationColumn; });
        for (const auto& c : central->columns)
            if (c.name != kStationColumn || station_has_station) central_columns.push_back(c);
        ASSERT_EQ(central_columns.size(), station.columns.size()) << station.name;
        for (std::size_t i = 0; i < station.columns.size(); ++i) {
            EXPECT_EQ(central_columns[i].name, station.columns[i].name) << station.name;
            EXPECT_EQ(central_columns[i].type, mapping.at(station.columns[i].type)) << station.name << "." << station.columns[i].name;
            EXPECT_EQ(central_columns[i].nullable, station.columns[i].nullable) << station.name << "." << station.columns[i].name;
        }
    }
}

// The check itself notices drift: a column added on one side only, and a changed type.
TEST(SchemaDrift, ACentralColumnOutsideTheConceptsIsReported) {
    fleet_test::ScratchDatabase db;
    auto central = CentralCatalogue::open(db.url());
    {
        pqxx::connection c(db.url());
        pqxx::work tx(c);
        tx.exec("ALTER TABLE subjects ADD COLUMN nickname text");
        tx.exec("ALTER TABLE landmarks ALTER COLUMN x TYPE real");
        tx.commit();
    }
    const auto diff = joined(differences(central.describe_schema(), postgres_type_name, true));
    EXPECT_NE(diff.find("subjects column 7: nickname is not in schema_concepts"), std::string::npos) << diff;
    EXPECT_NE(diff.find("landmarks column 4: x has type real, not double precision"), std::string::npos) << diff;
}

}  // namespace
}  // namespace facestation::fleet
