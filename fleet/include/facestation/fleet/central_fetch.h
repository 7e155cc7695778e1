// A subject of another station taken from the fleet's centre for transfer and animation:
// its corresponded neutral mesh and displacement matrices read from the central catalogue's
// rows (the uploader sends meshes, topologies and matrices as rows with their blobs; only raw scans
// and images go to the object store), decoded into the same types the station's own catalogue gives,
// and verified: each blob's header checksum, the topology's SHA-256 against its row, the matrices'
// row count against the neutral's vertices.
//
// The subject is named "STATION/ID" or by its pseudonym (central_subject() in fleet_sync.h resolves
// it and applies the secrets files). Nothing is written on the station: the result is in memory, and
// its origin (fleet_origin) goes into the provenance of whatever is made from it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/storage/records.h"

namespace facestation::fleet {

struct CentralFace {
    std::string station;
    std::int64_t id = 0;  // the subject's id on its station
    std::string pseudonym;
    std::string kind;     // "scanned", "reconstructed", "artificial"
    std::string central;  // the centre's URL without user or password (for provenance)
    std::int64_t neutral_capture = 0;  // on the subject's station
    Mesh neutral;                      // corresponded (level 4): V, F, and colours / uv when stored
    std::vector<storage::StoredDisplacements> matrices;  // by pose; empty when fetched with require_matrices = false and there are none
    // The neutral capture's files at the centre, role -> SHA-256 (their bytes are objects in the
    // store, content-addressed: ObjectStore::get verifies them), for its texture.
    std::map<std::string, std::string> neutral_files;
};

struct CentralFetchOptions {
    bool require_matrices = true;  // false: a neutral is enough (a transfer target, a caricature)
    int connect_timeout_s = 10;
};

// Fetches `key` ("STATION/ID" or a pseudonym) from the centre at `central` (a URL with no password;
// `secrets` are KEY=VALUE files as for fleet join). The neutral is the one the matrices name
// (provenance_detail.neutral_capture), else the newest accepted neutral capture with a level-4 mesh.
// Errors, one line each: kNotFound ("no subject st1/9 at the centre", "subject S-... (st1/3) has no
// displacement matrices at the centre: process and sync it first", no corresponded neutral),
// kDisconnected (the centre unreachable), kCorrupt (a blob or hash that does not verify, matrices
// naming different neutrals), kInvalidArgument (a password in the URL).
CentralFace fetch_central_face(const std::string& central, const std::vector<std::string>& secrets, const std::string& key,
                               const CentralFetchOptions& options = {});

// `url` with any user (and password) removed: postgresql://u@h:5432/db -> postgresql://h:5432/db;
// key=value strings lose their user and password pairs.
std::string url_without_credentials(const std::string& url);

}  // namespace facestation::fleet
