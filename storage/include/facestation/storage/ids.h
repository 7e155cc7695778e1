// Typed row ids of the catalogue (STYLE.md section 3: ids are types, not ints), so that a capture id
// cannot be passed where a subject id is expected. The value is the SQLite rowid; 0 is never used.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>

namespace facestation::storage {

template <typename Tag>
struct Id {
    std::int64_t value = 0;

    constexpr Id() = default;
    constexpr explicit Id(std::int64_t v) : value(v) {}
    constexpr bool valid() const { return value > 0; }
    friend constexpr auto operator<=>(const Id&, const Id&) = default;
};

using SubjectId = Id<struct SubjectTag>;
using ConsentId = Id<struct ConsentTag>;
using SessionId = Id<struct SessionTag>;
using CaptureId = Id<struct CaptureTag>;
using LandmarkSetId = Id<struct LandmarkSetTag>;
using ModelId = Id<struct ModelTag>;
using JobId = Id<struct JobTag>;

}  // namespace facestation::storage

template <typename Tag>
struct std::hash<facestation::storage::Id<Tag>> {
    std::size_t operator()(const facestation::storage::Id<Tag>& id) const noexcept {
        return std::hash<std::int64_t>{}(id.value);
    }
};
