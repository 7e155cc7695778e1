// The one description of the catalogue's concepts: every table with its columns, their logical types
// and whether they may be NULL. Both catalogues follow it: the station's SQLite schema (schema.cpp's
// migrations) and the fleet's central PostgreSQL schema (central_schema.cpp's migrations, where every
// table also carries the `station` that produced the row). tests/fleet compares each live schema with
// this list, so neither can drift from the other silently: a change to one catalogue is a change here,
// and then a migration in the other.
#pragma once

#include <span>
#include <string_view>

namespace facestation::fleet {

// Logical column types; each catalogue maps them to its own (SQLite's storage classes, PostgreSQL's
// bigint / double precision / text / bytea).
enum class ColumnType { kInteger, kReal, kText, kBlob };

struct ColumnConcept {
    std::string_view name;
    ColumnType type;
    bool nullable = false;
};

struct TableConcept {
    std::string_view name;
    std::span<const ColumnConcept> columns;
};

// Every table of the catalogue at schema version kSchemaVersion, columns in declaration order.
std::span<const TableConcept> catalogue_concepts();

// The column every central table adds: the name of the station that produced the row (sessions has
// it on the station already).
inline constexpr std::string_view kStationColumn = "station";

std::string_view sqlite_type_name(ColumnType type);    // INTEGER, REAL, TEXT, BLOB
std::string_view postgres_type_name(ColumnType type);  // bigint, double precision, text, bytea

}  // namespace facestation::fleet
