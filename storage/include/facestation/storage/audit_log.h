// The catalogue's audit log (catalogue.audit()): every write names its actor; ids and counts only,
// never personal data. One facade of the Catalogue's database (catalogue.h gives the rules).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
struct CatalogueImpl;
}  // namespace detail

class AuditLog {
public:
    AuditLog(const AuditLog&) = delete;
    AuditLog& operator=(const AuditLog&) = delete;

    std::vector<AuditEntry> audit_log(int limit = 100) const;  // newest first
    // An action the catalogue does not see itself (an operator's login, override, export, ...), in the
    // audit log under this handle's actor. detail_json: ids and counts only, never a secret.
    void record_action(const std::string& action, const std::string& target_kind, std::int64_t target_id,
                       const std::string& detail_json = "{}");

private:
    friend struct detail::CatalogueImpl;
    explicit AuditLog(detail::CatalogueImpl& impl) : impl_(&impl) {}
    detail::CatalogueImpl* impl_;
};

}  // namespace facestation::storage
