// Catalogue subjects as Faces (catalogue_faces.h) from a real SQLite catalogue and file store: poses in
// enrolment order whatever order they were stored in, the uv stored with the mesh and the colour image
// as texture, a neutral-only subject, and the errors a person sees.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "faces_test_support.h"
#include "facestation/core/image_io.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_edits.h"
#include "facestation/storage/provenance.h"

namespace facestation::faces {
namespace {

using testing::TempDir;

struct Stored {
    storage::Subject subject;
    storage::CaptureId neutral;
};

// A subject with a neutral capture (its colour image in the store, its corresponded mesh with uv) and
// matrices for `poses`, stored in the order given.
Stored store_subject(storage::Catalogue& cat, const std::string& pseudonym, const std::vector<std::string>& poses) {
    Stored out;
    cat.write_batch([&] {
        out.subject = cat.registry().subject(cat.registry().add_subject(storage::NewSubject(pseudonym)));
        storage::NewSession ns;
        ns.subject = out.subject.id;
        ns.station = "test";
        ns.operator_name = "test";
        const auto session = cat.records().open_session(ns);
        storage::NewCapture c;
        c.session = session;
        c.pose = "neutral";
        c.verdict = storage::CaptureVerdict::kAccepted;
        c.files.push_back({"colour", "png", encode_png(testing::two_colour_image())});
        out.neutral = cat.records().add_capture(c);
        cat.records().put_mesh(out.neutral, 4, testing::grid_mesh());
        for (std::size_t k = 0; k < poses.size(); ++k) {
            storage::NewDisplacements d;
            d.subject = out.subject.id;
            d.pose = poses[k];
            d.capture = out.neutral;
            storage::MatrixProvenance provenance;
            provenance.neutral_capture = out.neutral;
            d.provenance_detail = storage::encode_provenance(provenance);
            d.D = storage::Displacements::Constant(testing::grid_mesh().V.rows(), 3, static_cast<float>(k + 1));
            cat.records().put_displacements(d);
        }
    });
    return out;
}

storage::CatalogueOptions create() {
    storage::CatalogueOptions o;
    o.create = true;
    o.actor = "test";
    return o;
}

TEST(CatalogueFaces, PosesComeInEnrolmentOrderWithTheStoredUvAndTheColourImage) {
    TempDir dir;
    {
        storage::Catalogue cat(dir.path(), create());
        store_subject(cat, "S-ONE", {"viseme_aa", "surprise", "eyes_closed", "joy", "fear"});
    }
    const auto cat = open_catalogue_read_only(dir.path());
    const Face face = load_face(cat, "S-ONE", true);
    const std::vector<std::string> expected{"joy", "fear", "surprise", "eyes_closed", "viseme_aa"};
    EXPECT_EQ(face.basis.names, expected);
    EXPECT_EQ(face.mesh.uv.rows(), face.mesh.V.rows());
    ASSERT_TRUE(face.texture.has_value());
    EXPECT_EQ(face.texture->width, 64);
    EXPECT_FALSE(face.origin.has_value());
    // "surprise" was stored second: its matrix holds 2 everywhere.
    EXPECT_DOUBLE_EQ(face.basis.displacements[2](0, 0), 2.0);
    EXPECT_EQ(face.neutral_capture, load_neutral(cat, "S-ONE", false).neutral_capture);
    EXPECT_TRUE(load_neutral(cat, "S-ONE", false).basis.names.empty());
    EXPECT_FALSE(load_face(cat, "S-ONE", false).texture.has_value());
}

TEST(CatalogueFaces, ANeutralOnlySubjectLoadsAsANeutralAndIsRefusedForAnimationInWords) {
    TempDir dir;
    {
        storage::Catalogue cat(dir.path(), create());
        store_subject(cat, "S-TARGET", {});
        store_subject(cat, "S-BASE", {"joy"});
    }
    const auto cat = open_catalogue_read_only(dir.path());
    const Face target = load_neutral(cat, "S-TARGET", true);
    EXPECT_EQ(target.mesh.V.rows(), testing::grid_mesh().V.rows());
    EXPECT_TRUE(target.texture.has_value());
    EXPECT_FACES_ERROR(load_face(cat, "S-TARGET", false), ErrorCode::kNotFound,
                       "subject S-TARGET has no displacement matrices: enrol and process it first");
    const auto processed = processed_subjects(cat);
    ASSERT_EQ(processed.size(), 1u);
    EXPECT_EQ(processed[0].pseudonym, "S-BASE");
    EXPECT_FACES_ERROR(load_face(cat, "S-NOBODY", false), ErrorCode::kNotFound, "S-NOBODY");
}

TEST(CatalogueFaces, AMissingCatalogueIsNamed) {
    TempDir dir;
    EXPECT_FACES_ERROR(open_catalogue_read_only(dir / "nothing-here"), ErrorCode::kNotFound, "no catalogue in");
}

TEST(CatalogueFaces, TheAverageBaseNeedsAnotherProcessedSubjectThanTheTarget) {
    TempDir dir;
    Stored only;
    {
        storage::Catalogue cat(dir.path(), create());
        only = store_subject(cat, "S-ONLY", {"joy"});
        store_subject(cat, "S-NEUTRAL", {});
    }
    const auto cat = open_catalogue_read_only(dir.path());
    std::vector<std::string> names;
    EXPECT_FACES_ERROR(average_base(cat, only.subject, &names), ErrorCode::kNotFound,
                       "the average base needs at least one processed subject besides S-ONLY");
    EXPECT_TRUE(names.empty());
}

}  // namespace
}  // namespace facestation::faces
