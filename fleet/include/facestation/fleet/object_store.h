// The fleet's object store: raw scans, images and blobs in an S3 bucket (Ceph's RADOS Gateway in the
// tests), content-addressed like the station's file store: an object's key is "sha256/<first two hex
// digits>/<all 64>", so an upload is idempotent (the same bytes, the same key) and every read is
// verified against its key. Requests are signed with AWS SigV4 and carry x-amz-content-sha256 (the
// body's SHA-256), so the gateway also checks each body it receives. Bodies above
// multipart_threshold go up as a multipart upload of part_size parts.
//
// "Already there" means listed in the bucket's index (ListObjectsV2), not merely readable (HEAD):
// a PUT cut short by the gateway's OSD stopping can leave an object that GET and HEAD serve but the
// bucket index lacks (seen on Ceph 16.2 in the fleet's fault test), so listings, `bucket stats`,
// lifecycle rules and multisite replication would skip it. put() sends such an object again, and
// the new PUT completes its index entry.
//
// Credentials come from the environment or a KEY=VALUE file (s3_credentials_from), never from a
// command line; no message names them.
//
// Threads: an ObjectStore holds no connection state (one libcurl handle per request), so its methods
// may be called from several threads at once.
//
// Errors (facestation::Error): kNotFound (no such object), kCorrupt (an object's bytes do not match its
// key), kTimeout (the gateway answered 408/503/504, e.g. while its OSD is down, or no answer within
// request_timeout_s), kDisconnected (nothing listening), kProtocol (refused: 403 and other 4xx),
// kIo (any other failure). Messages name the operation, the key, the HTTP status and S3's error code.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace facestation::fleet {

struct S3Credentials {
    std::string access_key;
    std::string secret_key;
};

// FACESTATION_S3_ACCESS_KEY and FACESTATION_S3_SECRET_KEY from the environment when both are set,
// otherwise from `file` (KEY=VALUE lines, as scripts/fleet/ceph-up writes DIR/s3.env). Throws
// Error(kNotFound) when neither has them.
S3Credentials s3_credentials_from(const std::optional<std::filesystem::path>& file = std::nullopt);

struct ObjectStoreConfig {
    std::string endpoint;  // http://127.0.0.1:PORT (path-style addressing)
    std::string bucket = "facestation";
    std::string region = "us-east-1";
    S3Credentials credentials;
    std::size_t multipart_threshold = 8u << 20;  // bodies above this go up in parts
    std::size_t part_size = 8u << 20;            // S3's minimum part is 5 MiB (but the last)
    long connect_timeout_s = 5;
    long request_timeout_s = 120;
};

class ObjectStore {
public:
    explicit ObjectStore(ObjectStoreConfig config);

    const ObjectStoreConfig& config() const { return config_; }

    // Creates the bucket when it does not exist (idempotent).
    void ensure_bucket() const;

    // Stores `bytes` under their SHA-256 and returns it (hex). An object already listed under that key
    // with that size is not sent again (one listing request); one readable but unlisted is.
    std::string put(std::string_view bytes) const;
    // The bytes stored under `sha256`, verified: Error(kCorrupt) when they do not match.
    std::string get(std::string_view sha256) const;
    // Readable (HEAD), whether or not the bucket's index lists it.
    bool contains(std::string_view sha256) const;
    // In the bucket's listing (what put() trusts).
    bool listed(std::string_view sha256) const;
    void remove(std::string_view sha256) const;

    static std::string key_of(std::string_view sha256);

    // The raw S3 operations under any key, unverified: for the content-addressed methods above and
    // for tests that need an object whose bytes do not match its name.
    void put_object(const std::string& key, std::string_view bytes) const;
    std::string get_object(const std::string& key) const;
    // Size and ETag of the object (a multipart upload's ETag ends in "-<parts>"), or nullopt when it
    // does not exist.
    struct ObjectInfo {
        std::size_t size = 0;
        std::string etag;
    };
    std::optional<ObjectInfo> head_object(const std::string& key) const;
    // The key's entry in the bucket's listing (ListObjectsV2 with prefix = key), or nullopt.
    std::optional<ObjectInfo> listed_object(const std::string& key) const;
    // Every key the bucket lists under `prefix`, in order (ListObjectsV2, page by page).
    std::vector<std::string> list_keys(const std::string& prefix = {}) const;
    void delete_object(const std::string& key) const;

private:
    void put_multipart(const std::string& key, std::string_view bytes) const;
    ObjectStoreConfig config_;
};

}  // namespace facestation::fleet
