// A matrix's provenance (provenance.h): the stored JSON text and the typed struct its readers use.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/storage/provenance.h"

namespace facestation::storage {
namespace {

// What the processing of a subject stores with a matrix (keys sorted, as written).
std::string processed_text() {
    nlohmann::json t = nlohmann::json::array();
    for (int k = 0; k < 16; ++k) t.push_back(k % 5 == 0 ? 1.0 : 0.001 * k);
    return nlohmann::json{{"method", "base mesh + 2 linear + 2 Loop subdivisions with normal projection; stable-region ICP"},
                          {"neutral_capture", 17},
                          {"alignment", {{"mask", "stable_regions"}, {"icp_rms_mm", 0.42}, {"expression_to_neutral", t}}},
                          {"quality", {{"coverage", 0.93}}}}
        .dump();
}

TEST(MatrixProvenance, ReadsTheTypedFieldsOfAProcessedMatrixAndWritesTheSameText) {
    const std::string text = processed_text();
    const MatrixProvenance p = decode_provenance(text);
    ASSERT_TRUE(p.neutral_capture.has_value());
    EXPECT_EQ(p.neutral_capture->value, 17);
    EXPECT_FALSE(p.artificial);
    EXPECT_EQ(p.method, "base mesh + 2 linear + 2 Loop subdivisions with normal projection; stable-region ICP");
    ASSERT_TRUE(p.expression_to_neutral.has_value());
    EXPECT_DOUBLE_EQ((*p.expression_to_neutral)(0, 0), 1.0);
    EXPECT_DOUBLE_EQ((*p.expression_to_neutral)(0, 1), 0.001);  // row-major
    EXPECT_DOUBLE_EQ((*p.expression_to_neutral)(1, 0), 0.004);
    // The rest is the record, without the typed fields.
    const auto record = nlohmann::json::parse(p.record_json);
    EXPECT_FALSE(record.contains("neutral_capture"));
    EXPECT_FALSE(record.at("alignment").contains("expression_to_neutral"));
    EXPECT_EQ(record.at("alignment").at("mask"), "stable_regions");
    EXPECT_EQ(encode_provenance(p), text);
}

TEST(MatrixProvenance, AnArtificialMatrixNamesItsNeutral) {
    MatrixProvenance p;
    p.neutral_capture = CaptureId(5);
    p.artificial = true;
    const std::string text = encode_provenance(p);
    EXPECT_EQ(nlohmann::json::parse(text), (nlohmann::json{{"neutral_capture", 5}, {"artificial", true}}));
    EXPECT_EQ(decode_provenance(text), p);
}

TEST(MatrixProvenance, FreeTextIsKeptAsANoteAndNothingIsEmpty) {
    const MatrixProvenance note = decode_provenance("model 3 from subject 1");
    EXPECT_EQ(note.note, "model 3 from subject 1");
    EXPECT_FALSE(note.neutral_capture.has_value());
    EXPECT_EQ(encode_provenance(note), "model 3 from subject 1");
    EXPECT_EQ(decode_provenance(""), MatrixProvenance{});
    EXPECT_EQ(encode_provenance(MatrixProvenance{}), "");
    // A neutral capture that is not a number is not one.
    EXPECT_FALSE(decode_provenance(R"({"neutral_capture": "17"})").neutral_capture.has_value());
}

TEST(MatrixProvenance, ARecordThatIsNotAJsonObjectIsRefused) {
    MatrixProvenance p;
    p.record_json = "[1, 2]";
    try {
        (void)encode_provenance(p);
        FAIL() << "encoded a record that is not an object";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    }
}

}  // namespace
}  // namespace facestation::storage
