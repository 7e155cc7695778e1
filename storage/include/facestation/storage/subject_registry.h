// The catalogue's subjects and their consent (catalogue.registry()): who was scanned, under which
// pseudonym, and what they agreed to. One facade of the Catalogue's database (catalogue.h gives the
// durability, thread and error rules every facade shares).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
struct CatalogueImpl;
}  // namespace detail

struct SubjectQuery {
    std::string text;  // substring of the pseudonym or display name; empty: all
    int limit = -1;    // -1: no limit
    int offset = 0;
};

class SubjectRegistry {
public:
    SubjectRegistry(const SubjectRegistry&) = delete;
    SubjectRegistry& operator=(const SubjectRegistry&) = delete;

    SubjectId add_subject(const NewSubject& subject);
    std::optional<Subject> find_subject(SubjectId id) const;
    std::optional<Subject> find_subject(const std::string& pseudonym) const;
    Subject subject(SubjectId id) const;  // throws kNotFound
    // Pseudonym or numeric id, as typed on the command line. Throws kNotFound.
    Subject resolve_subject(const std::string& pseudonym_or_id) const;
    std::vector<Subject> subjects(const SubjectQuery& query = {}) const;

    ConsentId record_consent(SubjectId subject, const std::vector<std::string>& purposes,
                             const std::string& operator_name, std::optional<TimeMs> given_ms = {});
    void withdraw_consent(ConsentId consent, const std::string& operator_name);
    std::vector<ConsentRecord> consents(SubjectId subject) const;
    // True when an unwithdrawn consent record names `purpose`.
    bool has_consent(SubjectId subject, const std::string& purpose) const;

private:
    friend struct detail::CatalogueImpl;
    explicit SubjectRegistry(detail::CatalogueImpl& impl) : impl_(&impl) {}
    detail::CatalogueImpl* impl_;
};

}  // namespace facestation::storage
