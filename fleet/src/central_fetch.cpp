// fetch_central_face() (central_fetch.h): a centre's subject read over libpqxx through the central
// catalogue's own connection setup (central_connection.h) after central_subject() (fleet_sync.h) has
// resolved the key and applied the secrets files, so neither is repeated here.
#include "facestation/fleet/central_fetch.h"

#include <algorithm>
#include <pqxx/pqxx>

#include "central_connection.h"
#include "facestation/core/error.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/storage/blob_format.h"
#include "facestation/storage/provenance.h"
#include "facestation/storage/sha256.h"

namespace facestation::fleet {

using storage::StoredDisplacements;
using storage::SubjectId;
using storage::CaptureId;
using storage::CaptureVerdict;
using storage::Provenance;
using storage::decode_displacements;
using storage::decode_vertices;
using storage::decode_topology;
using storage::sha256_hex;

namespace {

using detail::one_line;

std::string bytes_of(const pqxx::field& f) {
    const pqxx::binarystring b(f);
    return std::string(b.get(), b.size());
}

Provenance provenance_from(const std::string& text) {
    for (const auto p : {Provenance::kOwn, Provenance::kBase, Provenance::kTransfer})
        if (to_string(p) == text) return p;
    return Provenance::kOwn;
}

// The neutral capture a matrix was computed against (its provenance_detail), as the station's loader reads it.
std::int64_t neutral_capture_of(const std::string& who, const StoredDisplacements& d) {
    const auto neutral = storage::decode_provenance(d.provenance_detail).neutral_capture;
    if (!neutral)
        throw_error(ErrorCode::kCorrupt, "subject " + who + ": the " + d.pose +
                                             " matrix at the centre does not name its neutral capture (provenance_detail)");
    return neutral->value;
}


}  // namespace

std::string url_without_credentials(const std::string& url) {
    const auto scheme = url.find("://");
    if (scheme != std::string::npos) {
        const auto start = scheme + 3;
        const auto at = url.find('@', start);
        const auto end = url.find_first_of("/?", start);
        std::string out = url;
        if (at != std::string::npos && (end == std::string::npos || at < end)) out = url.substr(0, start) + url.substr(at + 1);
        // Query parameters naming a user or password go too.
        const auto q = out.find('?');
        if (q == std::string::npos) return out;
        std::string kept;
        std::size_t pos = q + 1;
        while (pos <= out.size()) {
            const auto amp = std::min(out.find('&', pos), out.size());
            const auto item = out.substr(pos, amp - pos);
            if (!item.empty() && item.rfind("user=", 0) != 0 && item.rfind("password=", 0) != 0)
                kept += (kept.empty() ? "" : "&") + item;
            pos = amp + 1;
        }
        return out.substr(0, q) + (kept.empty() ? "" : "?" + kept);
    }
    // key=value form: drop user= and password= pairs.
    std::string kept;
    std::size_t pos = 0;
    while (pos < url.size()) {
        const auto space = std::min(url.find(' ', pos), url.size());
        const auto item = url.substr(pos, space - pos);
        if (!item.empty() && item.rfind("user=", 0) != 0 && item.rfind("password=", 0) != 0)
            kept += (kept.empty() ? "" : " ") + item;
        pos = space + 1;
    }
    return kept;
}

CentralFace fetch_central_face(const std::string& central, const std::vector<std::string>& secrets, const std::string& key,
                               const CentralFetchOptions& options) {
    // Resolves STATION/ID or a pseudonym, applies the secrets files (PGPASSFILE, ...) and says
    // "no subject ... at the centre" or "cannot connect ..." in one line.
    const CentralSubject found = central_subject(central, secrets, key);
    CentralFace face;
    face.station = found.station;
    face.id = found.id;
    face.pseudonym = found.pseudonym;
    face.kind = found.kind;
    face.central = url_without_credentials(central);
    const std::string who = found.pseudonym + " (" + found.station + "/" + std::to_string(found.id) + ")";
    const std::string conninfo = detail::central_conninfo(central, options.connect_timeout_s);
    try {
        pqxx::connection connection(conninfo);
        // One snapshot: a sync replacing the subject's tree meanwhile is seen entirely or not at all.
        pqxx::transaction<pqxx::repeatable_read, pqxx::read_only> tx(connection);
        const auto matrices = tx.exec_params(
            "SELECT pose, capture_id, provenance, provenance_detail, created_ms, rows, blob FROM displacements "
            "WHERE station = $1 AND subject_id = $2 ORDER BY pose",
            face.station, face.id);
        for (const auto& row : matrices) {
            StoredDisplacements d;
            d.subject = SubjectId(face.id);
            d.pose = row[0].as<std::string>();
            if (!row[1].is_null()) d.capture = CaptureId(row[1].as<std::int64_t>());
            d.provenance = provenance_from(row[2].as<std::string>());
            d.provenance_detail = row[3].as<std::string>();
            d.created_ms = row[4].as<std::int64_t>();
            d.D = decode_displacements(bytes_of(row[6]), "subject " + who + " pose " + d.pose);
            if (d.D.rows() != row[5].as<std::int64_t>())
                throw_error(ErrorCode::kCorrupt, "subject " + who + ": the " + d.pose + " matrix has " + std::to_string(d.D.rows()) +
                                                     " rows, its row says " + row[5].as<std::string>());
            face.matrices.push_back(std::move(d));
        }
        if (face.matrices.empty() && options.require_matrices)
            throw_error(ErrorCode::kNotFound,
                        "subject " + who + " has no displacement matrices at the centre: process and sync it first");

        if (!face.matrices.empty()) {
            face.neutral_capture = neutral_capture_of(who, face.matrices.front());
            for (const auto& m : face.matrices)
                if (neutral_capture_of(who, m) != face.neutral_capture)
                    throw_error(ErrorCode::kCorrupt, "subject " + who + ": its matrices at the centre refer to different neutral captures");
        } else {
            const auto r = tx.exec_params(
                "SELECT c.id FROM captures c JOIN sessions s ON s.station = c.station AND s.id = c.session_id "
                "JOIN meshes m ON m.station = c.station AND m.capture_id = c.id AND m.level = 4 "
                "WHERE s.station = $1 AND s.subject_id = $2 AND c.pose = 'neutral' AND c.verdict = $3 ORDER BY c.id DESC LIMIT 1",
                face.station, face.id, std::string(to_string(CaptureVerdict::kAccepted)));
            if (r.empty())
                throw_error(ErrorCode::kNotFound, "subject " + who + " has no corresponded neutral mesh at the centre: process and sync it first");
            face.neutral_capture = r[0][0].as<std::int64_t>();
        }

        // The mesh of the neutral capture, which must be the subject's own.
        const auto mesh = tx.exec_params(
            "SELECT m.vertex_count, m.vertices, t.sha256, t.blob FROM meshes m "
            "JOIN mesh_topologies t ON t.station = m.station AND t.id = m.topology_id "
            "JOIN captures c ON c.station = m.station AND c.id = m.capture_id "
            "JOIN sessions s ON s.station = c.station AND s.id = c.session_id "
            "WHERE m.station = $1 AND m.capture_id = $2 AND m.level = 4 AND s.subject_id = $3",
            face.station, face.neutral_capture, face.id);
        if (mesh.empty())
            throw_error(ErrorCode::kNotFound, "subject " + who + " has no corresponded neutral mesh at the centre (capture " +
                                                  std::to_string(face.neutral_capture) + "): process and sync it first");
        const std::string what = "subject " + who + " capture " + std::to_string(face.neutral_capture) + " level 4";
        decode_vertices(bytes_of(mesh[0][1]), what, face.neutral);
        const std::string topology = bytes_of(mesh[0][3]);
        if (sha256_hex(topology) != mesh[0][2].as<std::string>())
            throw_error(ErrorCode::kCorrupt, what + ": the topology does not match its SHA-256 at the centre");
        face.neutral.F = decode_topology(topology, what);
        if (face.neutral.V.rows() != mesh[0][0].as<std::int64_t>())
            throw_error(ErrorCode::kCorrupt, what + ": " + std::to_string(face.neutral.V.rows()) + " vertices, its row says " +
                                                 mesh[0][0].as<std::string>());
        for (const auto& row : tx.exec_params("SELECT role, sha256 FROM capture_files WHERE station = $1 AND capture_id = $2",
                                              face.station, face.neutral_capture))
            face.neutral_files[row[0].as<std::string>()] = row[1].as<std::string>();
        for (const auto& m : face.matrices)
            if (m.D.rows() != face.neutral.V.rows())
                throw_error(ErrorCode::kCorrupt, "subject " + who + ": the " + m.pose + " matrix has " + std::to_string(m.D.rows()) +
                                                     " rows, its neutral mesh " + std::to_string(face.neutral.V.rows()) + " vertices");
        tx.commit();
    } catch (...) {
        try {
            detail::rethrow_pq("cannot read subject " + who + " from the central catalogue");
        } catch (const Error& e) {
            throw Error(e.code(), one_line(e.what()));
        }
    }
    return face;
}

}  // namespace facestation::fleet
