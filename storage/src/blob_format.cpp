// Encoding and decoding of the catalogue's blobs (see blob_format.h). Little-endian on disk; the
// station runs on x86-64 and aarch64, both little-endian, so payloads are copied as they are and a
// big-endian build is refused at compile time rather than silently misread.
#include "facestation/storage/blob_format.h"

#include <array>
#include <bit>
#include <cstring>

#include "facestation/core/error.h"

static_assert(std::endian::native == std::endian::little, "blob formats assume a little-endian host");

namespace facestation::storage {

namespace {

constexpr std::uint16_t kFlagColours = 1;
constexpr std::uint16_t kFlagUv = 2;

struct Header {
    char magic[4];
    std::uint16_t version;
    std::uint16_t flags;
    std::uint32_t rows;
    std::uint32_t reserved;
    std::uint32_t crc;
};
static_assert(sizeof(Header) == kBlobHeaderSize);

std::string make_blob(const char* magic, std::uint16_t version, std::uint16_t flags, std::size_t rows,
                      std::string payload) {
    Header h{};
    std::memcpy(h.magic, magic, 4);
    h.version = version;
    h.flags = flags;
    h.rows = static_cast<std::uint32_t>(rows);
    h.crc = crc32(payload);
    std::string out(sizeof h, '\0');
    std::memcpy(out.data(), &h, sizeof h);
    out += payload;
    return out;
}

// Checks magic, version and checksum; returns the header, payload after it.
Header open_blob(std::string_view blob, const char* magic, std::uint16_t version, const char* kind,
                 const std::string& what, std::string_view& payload) {
    if (blob.size() < sizeof(Header))
        throw_error(ErrorCode::kCorrupt, std::string(kind) + " blob of " + what + " is truncated (" +
                                             std::to_string(blob.size()) + " bytes)");
    Header h;
    std::memcpy(&h, blob.data(), sizeof h);
    if (std::memcmp(h.magic, magic, 4) != 0)
        throw_error(ErrorCode::kCorrupt, std::string(kind) + " blob of " + what + " has no " + magic + " header");
    if (h.version != version)
        throw_error(ErrorCode::kUnsupported, std::string(kind) + " blob version " + std::to_string(h.version) + " of " +
                                                 what + " is not supported (this build reads " +
                                                 std::to_string(version) + ")");
    payload = blob.substr(sizeof h);
    if (crc32(payload) != h.crc)
        throw_error(ErrorCode::kCorrupt, std::string(kind) + " blob of " + what + " fails its checksum");
    return h;
}

void expect_size(std::string_view payload, std::size_t expected, const char* kind, const std::string& what) {
    if (payload.size() != expected)
        throw_error(ErrorCode::kCorrupt, std::string(kind) + " blob of " + what + " has " +
                                             std::to_string(payload.size()) + " payload bytes, expected " +
                                             std::to_string(expected));
}

template <typename M>
void append(std::string& out, const M& m) {
    const auto* p = reinterpret_cast<const char*>(m.data());
    out.append(p, static_cast<std::size_t>(m.size()) * sizeof(typename M::Scalar));
}

template <typename M>
std::size_t take(std::string_view payload, std::size_t offset, M& m) {
    const std::size_t n = static_cast<std::size_t>(m.size()) * sizeof(typename M::Scalar);
    std::memcpy(m.data(), payload.data() + offset, n);
    return offset + n;
}

}  // namespace

std::uint32_t crc32(std::string_view bytes) {
    // Slicing-by-8 (Kounavis and Berry, Intel 2005): eight bytes per step. The checksum is verified
    // on every matrix load, and byte-at-a-time CRC alone would eat half of the 5 ms budget.
    static const auto tables = [] {
        std::array<std::array<std::uint32_t, 256>, 8> t{};
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[0][i] = c;
        }
        for (std::uint32_t i = 0; i < 256; ++i)
            for (std::size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xff];
        return t;
    }();
    std::uint32_t c = 0xFFFFFFFFu;
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
    std::size_t n = bytes.size();
    while (n >= 8) {
        std::uint32_t lo, hi;
        std::memcpy(&lo, p, 4);
        std::memcpy(&hi, p + 4, 4);
        lo ^= c;
        c = tables[7][lo & 0xff] ^ tables[6][(lo >> 8) & 0xff] ^ tables[5][(lo >> 16) & 0xff] ^ tables[4][lo >> 24] ^
            tables[3][hi & 0xff] ^ tables[2][(hi >> 8) & 0xff] ^ tables[1][(hi >> 16) & 0xff] ^ tables[0][hi >> 24];
        p += 8;
        n -= 8;
    }
    while (n--) c = tables[0][(c ^ *p++) & 0xff] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

std::uint16_t blob_version(std::string_view blob) {
    if (blob.size() < sizeof(Header)) throw_error(ErrorCode::kCorrupt, "blob is truncated");
    Header h;
    std::memcpy(&h, blob.data(), sizeof h);
    return h.version;
}

std::string encode_displacements(const Displacements& D) {
    std::string payload;
    append(payload, D);
    return make_blob("FSDM", kDisplacementBlobVersion, 0, static_cast<std::size_t>(D.rows()), std::move(payload));
}

Displacements decode_displacements(std::string_view blob, const std::string& what) {
    std::string_view payload;
    const Header h = open_blob(blob, "FSDM", kDisplacementBlobVersion, "displacement matrix", what, payload);
    expect_size(payload, std::size_t{h.rows} * 3 * sizeof(float), "displacement matrix", what);
    Displacements D(h.rows, 3);
    take(payload, 0, D);
    return D;
}

std::string encode_vertices(const Mesh& mesh) {
    const auto n = mesh.V.rows();
    std::uint16_t flags = 0;
    std::string payload;
    append(payload, mesh.V);
    if (mesh.colours.rows() == n && n > 0) {
        flags |= kFlagColours;
        append(payload, mesh.colours);
    }
    if (mesh.uv.rows() == n && n > 0) {
        flags |= kFlagUv;
        append(payload, mesh.uv);
    }
    return make_blob("FSMV", kVertexBlobVersion, flags, static_cast<std::size_t>(n), std::move(payload));
}

void decode_vertices(std::string_view blob, const std::string& what, Mesh& mesh) {
    std::string_view payload;
    const Header h = open_blob(blob, "FSMV", kVertexBlobVersion, "mesh vertex", what, payload);
    const std::size_t n = h.rows;
    std::size_t expected = n * 3 * sizeof(double);
    if (h.flags & kFlagColours) expected += n * 3;
    if (h.flags & kFlagUv) expected += n * 2 * sizeof(double);
    if (h.flags & ~(kFlagColours | kFlagUv))
        throw_error(ErrorCode::kUnsupported, "mesh vertex blob of " + what + " has unknown flags");
    expect_size(payload, expected, "mesh vertex", what);
    mesh.V.resize(static_cast<Eigen::Index>(n), 3);
    std::size_t at = take(payload, 0, mesh.V);
    mesh.colours.resize(0, 3);
    mesh.uv.resize(0, 2);
    if (h.flags & kFlagColours) {
        mesh.colours.resize(static_cast<Eigen::Index>(n), 3);
        at = take(payload, at, mesh.colours);
    }
    if (h.flags & kFlagUv) {
        mesh.uv.resize(static_cast<Eigen::Index>(n), 2);
        at = take(payload, at, mesh.uv);
    }
}

std::string encode_topology(const Triangles& F) {
    Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> F32 = F.cast<std::int32_t>();
    std::string payload;
    append(payload, F32);
    return make_blob("FSTP", kTopologyBlobVersion, 0, static_cast<std::size_t>(F.rows()), std::move(payload));
}

Triangles decode_topology(std::string_view blob, const std::string& what) {
    std::string_view payload;
    const Header h = open_blob(blob, "FSTP", kTopologyBlobVersion, "mesh topology", what, payload);
    expect_size(payload, std::size_t{h.rows} * 3 * sizeof(std::int32_t), "mesh topology", what);
    Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> F32(h.rows, 3);
    take(payload, 0, F32);
    return F32.cast<int>();
}

}  // namespace facestation::storage
