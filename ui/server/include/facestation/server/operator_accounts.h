// Operator accounts of the station's console: names and Argon2id password hashes
// (libsodium's crypto_pwhash_str with ALG_ARGON2ID13), kept in <data dir>/operators.json (mode 0600,
// written atomically) beside the catalogue, so that no schema step is needed for them. A password is
// never stored, logged or returned; only its hash is kept.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace facestation::server {

struct OperatorAccount {
    std::string name;
    std::string hash;  // crypto_pwhash_str output ("$argon2id$v=19$m=...")
    std::int64_t created_ms = 0;
};

class OperatorAccounts {
public:
    // The accounts file of a data directory (<dir>/operators.json); it need not exist yet.
    explicit OperatorAccounts(std::filesystem::path file);
    static std::filesystem::path file_in(const std::filesystem::path& data_dir);

    // Throws Error(kInvalidArgument) for an existing name, a name that is not 1-64 characters of
    // [A-Za-z0-9._-], or a password shorter than 8 characters.
    void add(const std::string& name, const std::string& password);
    // Throws Error(kNotFound) for an unknown name.
    void remove(const std::string& name);
    void set_password(const std::string& name, const std::string& password);
    // True when the name exists and the password matches. Takes the same time for an unknown name
    // (a dummy hash is verified) so that names cannot be probed by timing.
    bool verify(const std::string& name, const std::string& password) const;
    std::vector<OperatorAccount> list() const;

private:
    std::vector<OperatorAccount> load() const;
    void store(const std::vector<OperatorAccount>& accounts) const;
    std::filesystem::path file_;
};

// Argon2id hash of a password (interactive limits), and its check. Throws Error(kInternal) when
// libsodium fails (out of memory).
std::string hash_password(const std::string& password);
bool check_password(const std::string& hash, const std::string& password);

}  // namespace facestation::server
