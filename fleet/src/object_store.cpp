// The S3 object store over libcurl (libcurl4-openssl-dev) with its built-in SigV4 signing
// (CURLOPT_AWS_SIGV4). Why hand-written requests rather than an S3 library: Debian 12 has no
// maintained C++ S3 SDK package (no AWS SDK for C++, no MinIO C++ client); its only C library, libs3
// 2.0, predates SigV4 and is unmaintained. The five S3 operations used here (PUT, GET, HEAD, DELETE
// and the three multipart steps, ListObjectsV2) are plain HTTP, and libcurl signs them. The XML
// answers read (UploadId, an error's Code, a listing's Key, Size and ETag) are flat elements, found
// by hand rather than with an XML parser.
#include "facestation/fleet/object_store.h"

#include <curl/curl.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/storage/sha256.h"

namespace facestation::fleet {

using storage::is_sha256_hex;
using storage::sha256_hex;

namespace {

struct Response {
    long status = 0;
    std::string body;
    std::map<std::string, std::string> headers;  // names in lower case
    curl_off_t content_length = -1;
};

struct Upload {
    const char* data;
    std::size_t left;
};

std::size_t on_write(char* data, std::size_t size, std::size_t count, void* user) {
    static_cast<std::string*>(user)->append(data, size * count);
    return size * count;
}

std::size_t on_read(char* buffer, std::size_t size, std::size_t count, void* user) {
    auto* upload = static_cast<Upload*>(user);
    const std::size_t n = std::min(size * count, upload->left);
    std::copy(upload->data, upload->data + n, buffer);
    upload->data += n;
    upload->left -= n;
    return n;
}

std::size_t on_header(char* data, std::size_t size, std::size_t count, void* user) {
    const std::string line(data, size * count);
    const auto colon = line.find(':');
    if (colon != std::string::npos) {
        std::string name = line.substr(0, colon);
        for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        auto value = line.substr(colon + 1);
        const auto first = value.find_first_not_of(" \t");
        const auto last = value.find_last_not_of(" \t\r\n");
        value = first == std::string::npos ? "" : value.substr(first, last - first + 1);
        (*static_cast<std::map<std::string, std::string>*>(user))[name] = value;
    }
    return size * count;
}

// S3's URI encoding: unreserved characters stay, '/' stays in a key, everything else is %XX.
std::string uri_encode(std::string_view text, bool keep_slash) {
    static constexpr char kHex[] = "0123456789ABCDEF";
    std::string out;
    for (unsigned char c : text) {
        if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || (keep_slash && c == '/')) {
            out += static_cast<char>(c);
        } else {
            out += '%';
            out += kHex[c >> 4];
            out += kHex[c & 15];
        }
    }
    return out;
}

std::string xml_element(const std::string& xml, const std::string& name) {
    const auto open = xml.find("<" + name + ">");
    if (open == std::string::npos) return {};
    const auto start = open + name.size() + 2;
    const auto close = xml.find("</" + name + ">", start);
    return close == std::string::npos ? std::string{} : xml.substr(start, close - start);
}

// The five entities XML escapes text with (S3 listings escape keys and ETags).
std::string xml_unescape(const std::string& text) {
    static const std::pair<const char*, char> kEntities[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    std::string out;
    for (std::size_t i = 0; i < text.size();) {
        bool replaced = false;
        if (text[i] == '&')
            for (const auto& [entity, ch] : kEntities)
                if (text.compare(i, std::char_traits<char>::length(entity), entity) == 0) {
                    out += ch;
                    i += std::char_traits<char>::length(entity);
                    replaced = true;
                    break;
                }
        if (!replaced) out += text[i++];
    }
    return out;
}

void init_curl_once() {
    static std::once_flag once;
    std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

// One signed request. `query` is already canonical (sorted, encoded, "name=" for a bare name: curl
// signs the query string as written).
Response request(const ObjectStoreConfig& config, const std::string& method, const std::string& key,
                 const std::string& query, std::string_view body, const std::string& what) {
    init_curl_once();
    std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> handle(curl_easy_init(), &curl_easy_cleanup);
    if (!handle) throw_error(ErrorCode::kInternal, what + ": curl_easy_init failed");
    CURL* h = handle.get();
    std::string url = config.endpoint + "/" + uri_encode(config.bucket, false);
    if (!key.empty()) url += "/" + uri_encode(key, true);
    if (!query.empty()) url += "?" + query;
    const std::string sigv4 = "aws:amz:" + config.region + ":s3";

    curl_slist* headers = nullptr;
    // The body's hash: RGW refuses a SigV4 request without it and checks the body against it.
    headers = curl_slist_append(headers, ("x-amz-content-sha256: " + sha256_hex(body)).c_str());
    // No "Expect:" override to skip 100-continue: curl's SigV4 would sign the empty header, which the
    // gateway does not see, and refuse the request (SignatureDoesNotMatch).
    if (!body.empty()) headers = curl_slist_append(headers, "Content-Type: application/octet-stream");
    std::unique_ptr<curl_slist, decltype(&curl_slist_free_all)> header_list(headers, &curl_slist_free_all);

    Response response;
    Upload upload{body.data(), body.size()};
    curl_easy_setopt(h, CURLOPT_URL, url.c_str());
    curl_easy_setopt(h, CURLOPT_AWS_SIGV4, sigv4.c_str());
    curl_easy_setopt(h, CURLOPT_USERNAME, config.credentials.access_key.c_str());
    curl_easy_setopt(h, CURLOPT_PASSWORD, config.credentials.secret_key.c_str());
    curl_easy_setopt(h, CURLOPT_HTTPHEADER, headers);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT, config.connect_timeout_s);
    curl_easy_setopt(h, CURLOPT_TIMEOUT, config.request_timeout_s);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, on_write);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &response.body);
    curl_easy_setopt(h, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(h, CURLOPT_HEADERDATA, &response.headers);
    if (method == "HEAD") {
        curl_easy_setopt(h, CURLOPT_NOBODY, 1L);
    } else if (method == "PUT") {
        curl_easy_setopt(h, CURLOPT_UPLOAD, 1L);
        curl_easy_setopt(h, CURLOPT_READFUNCTION, on_read);
        curl_easy_setopt(h, CURLOPT_READDATA, &upload);
        curl_easy_setopt(h, CURLOPT_INFILESIZE_LARGE, static_cast<curl_off_t>(body.size()));
    } else if (method == "POST") {
        curl_easy_setopt(h, CURLOPT_POST, 1L);
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, body.data());
        curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
    } else if (method != "GET") {
        curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method.c_str());
    }
    const CURLcode rc = curl_easy_perform(h);
    if (rc != CURLE_OK) {
        const std::string reason = what + ": " + curl_easy_strerror(rc) + " (" + config.endpoint + ")";
        if (rc == CURLE_COULDNT_CONNECT || rc == CURLE_COULDNT_RESOLVE_HOST)
            throw_error(ErrorCode::kDisconnected, reason);
        if (rc == CURLE_OPERATION_TIMEDOUT) throw_error(ErrorCode::kTimeout, reason);
        throw_error(ErrorCode::kIo, reason);
    }
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &response.status);
    curl_easy_getinfo(h, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &response.content_length);
    return response;
}

// Throws for any answer but 2xx, with S3's error code.
void require_success(const Response& response, const std::string& what) {
    if (response.status >= 200 && response.status < 300) return;
    const std::string code = xml_element(response.body, "Code");
    const std::string reason =
        what + ": HTTP " + std::to_string(response.status) + (code.empty() ? "" : " " + code);
    switch (response.status) {
        case 404: throw_error(ErrorCode::kNotFound, reason);
        case 408:
        case 503:
        case 504:
            throw_error(ErrorCode::kTimeout, reason + " (is the object store's OSD down?)");
        default:
            if (response.status >= 400 && response.status < 500) throw_error(ErrorCode::kProtocol, reason);
            throw_error(ErrorCode::kIo, reason);
    }
}

std::string describe(const std::string& operation, const std::string& key) {
    return "object store " + operation + " " + (key.empty() ? "" : key);
}

}  // namespace

S3Credentials s3_credentials_from(const std::optional<std::filesystem::path>& file) {
    const char* access = std::getenv("FACESTATION_S3_ACCESS_KEY");
    const char* secret = std::getenv("FACESTATION_S3_SECRET_KEY");
    if (access && secret && *access && *secret) return {access, secret};
    if (!file)
        throw_error(ErrorCode::kNotFound,
                    "no object store credentials: set FACESTATION_S3_ACCESS_KEY and FACESTATION_S3_SECRET_KEY "
                    "or give a credentials file");
    std::ifstream in(*file);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read the credentials file " + file->string());
    S3Credentials credentials;
    std::string line;
    while (std::getline(in, line)) {
        const auto eq = line.find('=');
        if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
        const auto name = line.substr(0, eq);
        const auto value = line.substr(eq + 1);
        if (name == "FACESTATION_S3_ACCESS_KEY") credentials.access_key = value;
        if (name == "FACESTATION_S3_SECRET_KEY") credentials.secret_key = value;
    }
    if (credentials.access_key.empty() || credentials.secret_key.empty())
        throw_error(ErrorCode::kNotFound,
                    "the credentials file " + file->string() +
                        " has no FACESTATION_S3_ACCESS_KEY and FACESTATION_S3_SECRET_KEY");
    return credentials;
}

ObjectStore::ObjectStore(ObjectStoreConfig config) : config_(std::move(config)) {
    if (config_.endpoint.empty()) throw_error(ErrorCode::kInvalidArgument, "object store: no endpoint URL");
    while (!config_.endpoint.empty() && config_.endpoint.back() == '/') config_.endpoint.pop_back();
    if (config_.part_size < (5u << 20))
        throw_error(ErrorCode::kInvalidArgument, "object store: parts must be at least 5 MiB (S3's minimum)");
    if (config_.multipart_threshold < config_.part_size)
        throw_error(ErrorCode::kInvalidArgument, "object store: the multipart threshold must be at least one part");
}

std::string ObjectStore::key_of(std::string_view sha256) {
    if (!is_sha256_hex(sha256))
        throw_error(ErrorCode::kInvalidArgument, "not a SHA-256 content name: " + std::string(sha256));
    return "sha256/" + std::string(sha256.substr(0, 2)) + "/" + std::string(sha256);
}

void ObjectStore::ensure_bucket() const {
    const auto what = "object store: create bucket " + config_.bucket;
    const auto response = request(config_, "PUT", "", "", {}, what);
    // RGW answers 409 BucketAlreadyExists when this user already owns it on some versions.
    if (response.status == 409 && xml_element(response.body, "Code") == "BucketAlreadyOwnedByYou") return;
    require_success(response, what);
}

std::string ObjectStore::put(std::string_view bytes) const {
    const auto sha = sha256_hex(bytes);
    const auto key = key_of(sha);
    // The listing, not HEAD: an object an interrupted PUT left out of the bucket index is readable by
    // HEAD, and only a new PUT adds its entry (object_store.h).
    const auto present = listed_object(key);
    if (present && present->size == bytes.size()) return sha;
    put_object(key, bytes);
    return sha;
}

std::string ObjectStore::get(std::string_view sha256) const {
    const auto key = key_of(sha256);
    auto bytes = get_object(key);
    const auto actual = sha256_hex(bytes);
    if (actual != sha256)
        throw_error(ErrorCode::kCorrupt, "object " + key + " is corrupt: its " + std::to_string(bytes.size()) +
                                             " bytes hash to " + actual);
    return bytes;
}

bool ObjectStore::contains(std::string_view sha256) const { return head_object(key_of(sha256)).has_value(); }

bool ObjectStore::listed(std::string_view sha256) const { return listed_object(key_of(sha256)).has_value(); }

void ObjectStore::remove(std::string_view sha256) const { delete_object(key_of(sha256)); }

void ObjectStore::put_object(const std::string& key, std::string_view bytes) const {
    if (bytes.size() > config_.multipart_threshold) {
        put_multipart(key, bytes);
        return;
    }
    const auto what = describe("PUT", key);
    require_success(request(config_, "PUT", key, "", bytes, what), what);
}

void ObjectStore::put_multipart(const std::string& key, std::string_view bytes) const {
    auto what = describe("multipart start", key);
    auto started = request(config_, "POST", key, "uploads=", {}, what);
    require_success(started, what);
    const auto upload_id = xml_element(started.body, "UploadId");
    if (upload_id.empty()) throw_error(ErrorCode::kProtocol, what + ": no UploadId in the answer");
    const auto id_query = "uploadId=" + uri_encode(upload_id, false);
    try {
        std::string complete = "<CompleteMultipartUpload>";
        int part = 0;
        for (std::size_t offset = 0; offset < bytes.size(); offset += config_.part_size) {
            ++part;
            const auto chunk = bytes.substr(offset, config_.part_size);
            what = describe("PUT part " + std::to_string(part) + " of", key);
            const auto answer =
                request(config_, "PUT", key, "partNumber=" + std::to_string(part) + "&" + id_query, chunk, what);
            require_success(answer, what);
            const auto etag = answer.headers.find("etag");
            if (etag == answer.headers.end()) throw_error(ErrorCode::kProtocol, what + ": no ETag in the answer");
            complete += "<Part><PartNumber>" + std::to_string(part) + "</PartNumber><ETag>" + etag->second +
                        "</ETag></Part>";
        }
        complete += "</CompleteMultipartUpload>";
        what = describe("multipart complete", key);
        const auto done = request(config_, "POST", key, id_query, complete, what);
        require_success(done, what);
        // S3 may answer 200 and still report an error in the body.
        if (done.body.find("<Error>") != std::string::npos)
            throw_error(ErrorCode::kIo, what + ": " + xml_element(done.body, "Code"));
    } catch (...) {
        // Best effort: the parts of an abandoned upload would otherwise stay in the bucket.
        try {
            request(config_, "DELETE", key, id_query, {}, describe("multipart abort", key));
        } catch (...) {
        }
        throw;
    }
}

std::string ObjectStore::get_object(const std::string& key) const {
    const auto what = describe("GET", key);
    auto response = request(config_, "GET", key, "", {}, what);
    require_success(response, what);
    return std::move(response.body);
}

std::optional<ObjectStore::ObjectInfo> ObjectStore::head_object(const std::string& key) const {
    const auto what = describe("HEAD", key);
    const auto response = request(config_, "HEAD", key, "", {}, what);
    if (response.status == 404) return std::nullopt;
    require_success(response, what);
    ObjectInfo info;
    info.size = response.content_length < 0 ? 0 : static_cast<std::size_t>(response.content_length);
    const auto etag = response.headers.find("etag");
    if (etag != response.headers.end()) info.etag = etag->second;
    return info;
}

namespace {

struct ListPage {
    std::vector<std::pair<std::string, ObjectStore::ObjectInfo>> entries;
    std::string next_token;  // empty: the last page
};

ListPage list_page(const ObjectStoreConfig& config, const std::string& prefix, int max_keys, const std::string& token) {
    // The query's parameters in canonical (sorted) order: curl signs it as written.
    std::string query;
    if (!token.empty()) query += "continuation-token=" + uri_encode(token, false) + "&";
    query += "list-type=2&max-keys=" + std::to_string(max_keys);
    if (!prefix.empty()) query += "&prefix=" + uri_encode(prefix, false);
    const auto what = describe("list", prefix);
    const auto response = request(config, "GET", "", query, {}, what);
    require_success(response, what);
    ListPage page;
    const auto& xml = response.body;
    for (auto at = xml.find("<Contents>"); at != std::string::npos; at = xml.find("<Contents>", at + 10)) {
        const auto end = xml.find("</Contents>", at);
        if (end == std::string::npos) throw_error(ErrorCode::kProtocol, what + ": a truncated listing");
        const auto entry = xml.substr(at, end - at);
        ObjectStore::ObjectInfo info;
        info.size = static_cast<std::size_t>(std::stoull("0" + xml_element(entry, "Size")));
        info.etag = xml_unescape(xml_element(entry, "ETag"));
        page.entries.emplace_back(xml_unescape(xml_element(entry, "Key")), std::move(info));
    }
    if (xml_element(xml, "IsTruncated") == "true") {
        page.next_token = xml_unescape(xml_element(xml, "NextContinuationToken"));
        if (page.next_token.empty()) throw_error(ErrorCode::kProtocol, what + ": truncated without a continuation token");
    }
    return page;
}

}  // namespace

std::optional<ObjectStore::ObjectInfo> ObjectStore::listed_object(const std::string& key) const {
    if (key.empty()) throw_error(ErrorCode::kInvalidArgument, "object store: listing an empty key");
    // Keys sort in byte order and a key is a prefix of itself, so when it is listed it comes first.
    auto page = list_page(config_, key, 1, {});
    if (page.entries.empty() || page.entries.front().first != key) return std::nullopt;
    return std::move(page.entries.front().second);
}

std::vector<std::string> ObjectStore::list_keys(const std::string& prefix) const {
    std::vector<std::string> keys;
    std::string token;
    // Bounded: 10,000 pages of 1,000 keys.
    for (int pages = 0; pages < 10000; ++pages) {
        auto page = list_page(config_, prefix, 1000, token);
        for (auto& [key, info] : page.entries) keys.push_back(std::move(key));
        if (page.next_token.empty()) return keys;
        token = std::move(page.next_token);
    }
    throw_error(ErrorCode::kIo, describe("list", prefix) + ": more than 10,000 pages");
}

void ObjectStore::delete_object(const std::string& key) const {
    const auto what = describe("DELETE", key);
    const auto response = request(config_, "DELETE", key, "", {}, what);
    if (response.status == 404) return;
    require_success(response, what);
}

}  // namespace facestation::fleet
