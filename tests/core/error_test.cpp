// The error family: stable names, distinct exit statuses, recoverability.
#include <gtest/gtest.h>

#include <set>

#include "facestation/core/error.h"

using namespace facestation;

TEST(Error, CodesHaveStableNamesAndDistinctStatuses) {
    std::set<int> statuses;
    std::set<std::string_view> names;
    for (int c = 0; c <= static_cast<int>(ErrorCode::kInternal); ++c) {
        const auto code = static_cast<ErrorCode>(c);
        EXPECT_TRUE(statuses.insert(exit_status(code)).second);
        EXPECT_TRUE(names.insert(error_code_name(code)).second);
        EXPECT_NE(exit_status(code), 0);
    }
    EXPECT_EQ(error_code_name(ErrorCode::kNotFound), "not_found");
}

TEST(Error, OnlyTransientFailuresAreRecoverable) {
    EXPECT_TRUE(Error(ErrorCode::kTimeout, "t").recoverable());
    EXPECT_TRUE(Error(ErrorCode::kDisconnected, "d").recoverable());
    EXPECT_FALSE(Error(ErrorCode::kCorrupt, "c").recoverable());
    EXPECT_FALSE(Error(ErrorCode::kInvalidArgument, "i").recoverable());
}
