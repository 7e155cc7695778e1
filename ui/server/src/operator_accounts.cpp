// OperatorAccounts (operator_accounts.h): Argon2id through libsodium; the file through atomic_file.h.
#include "facestation/server/operator_accounts.h"

#include <sodium.h>

#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/storage/records.h"

namespace facestation::server {

namespace {

void init_sodium() {
    static const int result = sodium_init();
    if (result < 0) throw_error(ErrorCode::kInternal, "libsodium could not be initialised");
}

void check_name(const std::string& name) {
    bool ok = !name.empty() && name.size() <= 64;
    for (const char c : name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-');
    if (!ok) throw_error(ErrorCode::kInvalidArgument, "an operator name is 1-64 characters of letters, digits, '.', '_' and '-'");
}

void check_new_password(const std::string& password) {
    if (password.size() < 8) throw_error(ErrorCode::kInvalidArgument, "a password needs at least 8 characters");
    if (password.size() > 1024) throw_error(ErrorCode::kInvalidArgument, "a password has at most 1024 characters");
}

// One writer at a time within the process (the server and a test may share it); the file is
// replaced atomically, so readers in other processes see the old or the new list.
std::mutex& file_mutex() {
    static std::mutex m;
    return m;
}

}  // namespace

std::string hash_password(const std::string& password) {
    init_sodium();
    char out[crypto_pwhash_STRBYTES];
    if (crypto_pwhash_str_alg(out, password.data(), password.size(), crypto_pwhash_OPSLIMIT_INTERACTIVE,
                              crypto_pwhash_MEMLIMIT_INTERACTIVE, crypto_pwhash_ALG_ARGON2ID13) != 0)
        throw_error(ErrorCode::kInternal, "Argon2id hashing failed (out of memory)");
    return out;
}

bool check_password(const std::string& hash, const std::string& password) {
    init_sodium();
    if (hash.size() >= crypto_pwhash_STRBYTES) return false;
    return crypto_pwhash_str_verify(hash.c_str(), password.data(), password.size()) == 0;
}

OperatorAccounts::OperatorAccounts(std::filesystem::path file) : file_(std::move(file)) {}

std::filesystem::path OperatorAccounts::file_in(const std::filesystem::path& data_dir) { return data_dir / "operators.json"; }

std::vector<OperatorAccount> OperatorAccounts::load() const {
    std::ifstream in(file_);
    if (!in) return {};
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(ss.str());
    } catch (const std::exception&) {
        throw_error(ErrorCode::kCorrupt, file_.string() + ": not a valid accounts file");
    }
    std::vector<OperatorAccount> out;
    for (const auto& a : j.value("operators", nlohmann::json::array()))
        out.push_back({a.at("name").get<std::string>(), a.at("hash").get<std::string>(), a.value("created_ms", std::int64_t{0})});
    return out;
}

void OperatorAccounts::store(const std::vector<OperatorAccount>& accounts) const {
    nlohmann::json j{{"operators", nlohmann::json::array()}};
    for (const auto& a : accounts) j["operators"].push_back({{"name", a.name}, {"hash", a.hash}, {"created_ms", a.created_ms}});
    if (!file_.parent_path().empty()) std::filesystem::create_directories(file_.parent_path());
    write_file_atomically(file_, j.dump(2) + "\n");
    std::filesystem::permissions(file_, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
}

void OperatorAccounts::add(const std::string& name, const std::string& password) {
    check_name(name);
    check_new_password(password);
    const std::string hash = hash_password(password);
    const std::lock_guard lock(file_mutex());
    auto accounts = load();
    for (const auto& a : accounts)
        if (a.name == name) throw_error(ErrorCode::kInvalidArgument, "operator \"" + name + "\" exists already");
    accounts.push_back({name, hash, storage::now_ms()});
    store(accounts);
}

void OperatorAccounts::remove(const std::string& name) {
    const std::lock_guard lock(file_mutex());
    auto accounts = load();
    const auto before = accounts.size();
    std::erase_if(accounts, [&](const OperatorAccount& a) { return a.name == name; });
    if (accounts.size() == before) throw_error(ErrorCode::kNotFound, "no operator \"" + name + "\"");
    store(accounts);
}

void OperatorAccounts::set_password(const std::string& name, const std::string& password) {
    check_new_password(password);
    const std::string hash = hash_password(password);
    const std::lock_guard lock(file_mutex());
    auto accounts = load();
    for (auto& a : accounts)
        if (a.name == name) {
            a.hash = hash;
            store(accounts);
            return;
        }
    throw_error(ErrorCode::kNotFound, "no operator \"" + name + "\"");
}

bool OperatorAccounts::verify(const std::string& name, const std::string& password) const {
    // A fixed hash for unknown names, so that a miss costs one Argon2id verification like a hit.
    static const std::string dummy = hash_password("facestation-no-such-operator");
    std::vector<OperatorAccount> accounts;
    {
        const std::lock_guard lock(file_mutex());
        accounts = load();
    }
    for (const auto& a : accounts)
        if (a.name == name) return check_password(a.hash, password);
    (void)check_password(dummy, password);
    return false;
}

std::vector<OperatorAccount> OperatorAccounts::list() const {
    const std::lock_guard lock(file_mutex());
    return load();
}

}  // namespace facestation::server
