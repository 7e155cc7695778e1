// The catalogue's tables and columns as one list (schema_concepts.h), written from schema.cpp's
// migrations at version 3. Adding a column: here, a station migration and a central migration.
#include "facestation/fleet/schema_concepts.h"

namespace facestation::fleet {

namespace {

using T = ColumnType;
constexpr bool kNull = true;

constexpr ColumnConcept kSubjects[] = {{"id", T::kInteger},         {"pseudonym", T::kText},
                                       {"display_name", T::kText, kNull}, {"created_ms", T::kInteger},
                                       {"kind", T::kText},          {"provenance", T::kText}};
constexpr ColumnConcept kConsents[] = {{"id", T::kInteger},       {"subject_id", T::kInteger},
                                       {"purposes", T::kText},    {"given_ms", T::kInteger},
                                       {"operator", T::kText},    {"withdrawn_ms", T::kInteger, kNull},
                                       {"withdrawn_by", T::kText, kNull}};
constexpr ColumnConcept kSessions[] = {{"id", T::kInteger},      {"subject_id", T::kInteger}, {"station", T::kText},
                                       {"operator", T::kText},   {"mode", T::kText},          {"state", T::kText},
                                       {"started_ms", T::kInteger}, {"ended_ms", T::kInteger, kNull}};
constexpr ColumnConcept kCaptures[] = {{"id", T::kInteger},          {"session_id", T::kInteger},
                                       {"pose", T::kText},           {"attempt", T::kInteger},
                                       {"device_serials", T::kText}, {"settings", T::kText},
                                       {"captured_ms", T::kInteger}, {"quality", T::kText},
                                       {"verdict", T::kText},        {"verdict_reason", T::kText}};
constexpr ColumnConcept kRawFiles[] = {
    {"sha256", T::kText}, {"size", T::kInteger}, {"kind", T::kText}, {"created_ms", T::kInteger}};
constexpr ColumnConcept kCaptureFiles[] = {{"capture_id", T::kInteger}, {"role", T::kText}, {"sha256", T::kText}};
constexpr ColumnConcept kLandmarkSets[] = {{"id", T::kInteger},
                                           {"capture_id", T::kInteger},
                                           {"source", T::kText},
                                           {"author", T::kText},
                                           {"created_ms", T::kInteger},
                                           {"model_id", T::kInteger, kNull},
                                           {"overall_confidence", T::kReal, kNull},
                                           {"review", T::kText},
                                           {"review_reasons", T::kText}};
constexpr ColumnConcept kLandmarks[] = {{"set_id", T::kInteger}, {"idx", T::kInteger}, {"name", T::kText},
                                        {"x", T::kReal},         {"y", T::kReal},      {"z", T::kReal},
                                        {"confidence", T::kReal, kNull}};
constexpr ColumnConcept kMeshTopologies[] = {
    {"id", T::kInteger}, {"sha256", T::kText}, {"triangle_count", T::kInteger}, {"blob", T::kBlob}};
constexpr ColumnConcept kMeshes[] = {{"id", T::kInteger},           {"capture_id", T::kInteger},
                                     {"level", T::kInteger},        {"vertex_count", T::kInteger},
                                     {"topology_id", T::kInteger},  {"vertices", T::kBlob},
                                     {"created_ms", T::kInteger}};
constexpr ColumnConcept kDisplacements[] = {{"id", T::kInteger},         {"subject_id", T::kInteger},
                                            {"pose", T::kText},          {"capture_id", T::kInteger, kNull},
                                            {"rows", T::kInteger},       {"blob", T::kBlob},
                                            {"created_ms", T::kInteger}, {"provenance", T::kText},
                                            {"provenance_detail", T::kText}};
constexpr ColumnConcept kModels[] = {{"id", T::kInteger},         {"kind", T::kText},   {"name", T::kText},
                                     {"created_ms", T::kInteger}, {"stale", T::kInteger}, {"blob", T::kBlob},
                                     {"purpose", T::kText},       {"format_version", T::kInteger}};
constexpr ColumnConcept kModelTrainingSet[] = {{"model_id", T::kInteger}, {"subject_id", T::kInteger}};
constexpr ColumnConcept kJobs[] = {{"id", T::kInteger},          {"kind", T::kText},
                                   {"subject_id", T::kInteger, kNull}, {"capture_id", T::kInteger, kNull},
                                   {"state", T::kText},          {"attempts", T::kInteger},
                                   {"last_error", T::kText},     {"created_ms", T::kInteger},
                                   {"updated_ms", T::kInteger}};
constexpr ColumnConcept kAuditLog[] = {{"id", T::kInteger},      {"time_ms", T::kInteger}, {"actor", T::kText},
                                       {"action", T::kText},     {"target_kind", T::kText},
                                       {"target_id", T::kInteger}, {"detail", T::kText}};

constexpr TableConcept kTables[] = {
    {"subjects", kSubjects},
    {"consents", kConsents},
    {"sessions", kSessions},
    {"captures", kCaptures},
    {"raw_files", kRawFiles},
    {"capture_files", kCaptureFiles},
    {"landmark_sets", kLandmarkSets},
    {"landmarks", kLandmarks},
    {"mesh_topologies", kMeshTopologies},
    {"meshes", kMeshes},
    {"displacements", kDisplacements},
    {"models", kModels},
    {"model_training_set", kModelTrainingSet},
    {"jobs", kJobs},
    {"audit_log", kAuditLog},
};

}  // namespace

std::span<const TableConcept> catalogue_concepts() { return kTables; }

std::string_view sqlite_type_name(ColumnType type) {
    switch (type) {
        case ColumnType::kInteger: return "INTEGER";
        case ColumnType::kReal: return "REAL";
        case ColumnType::kText: return "TEXT";
        case ColumnType::kBlob: return "BLOB";
    }
    return "?";
}

std::string_view postgres_type_name(ColumnType type) {
    switch (type) {
        case ColumnType::kInteger: return "bigint";
        case ColumnType::kReal: return "double precision";
        case ColumnType::kText: return "text";
        case ColumnType::kBlob: return "bytea";
    }
    return "?";
}

}  // namespace facestation::fleet
