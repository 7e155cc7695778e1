// Shared set-up of the fleet tests: where the fixture's PostgreSQL server and S3 gateway are
// (BUILD/fleet-cluster.env, written by tests/fleet/cluster), throw-away databases, and the object
// store's configuration. Secrets are read from the cluster's files, never written anywhere.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <map>
#include <pqxx/pqxx>
#include <string>
#include <tuple>

#include "facestation/core/error.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/fleet/object_store.h"

namespace facestation::fleet_test {

// KEY=VALUE lines of a file; none when it cannot be read (the callers say what is missing).
inline std::map<std::string, std::string> read_env_file(const std::string& path) {
    try {
        return fleet::read_key_value_file(path);
    } catch (const Error&) {
        return {};
    }
}

// The fixture's settings; fails the test when the fixture did not run (run through ctest).
inline std::map<std::string, std::string> cluster() {
    const char* path = std::getenv("FACESTATION_FLEET_ENV");
    if (!path) ADD_FAILURE() << "FACESTATION_FLEET_ENV is not set: run the fleet tests through ctest (fixture fleet_cluster)";
    auto values = read_env_file(path ? path : "");
    if (values.empty()) ADD_FAILURE() << "no fleet cluster settings in " << (path ? path : "(unset)");
    return values;
}

// The fixture's secrets files and the object store's URL: {PostgreSQL env file, S3 env file, S3 URL}.
inline std::tuple<std::string, std::string, std::string> cluster_files() {
    auto values = cluster();
    const auto s3_env = values["FACESTATION_S3_ENV"];
    const auto s3 = read_env_file(s3_env);
    return {values["FACESTATION_PG_ENV"], s3_env, s3.count("FACESTATION_S3_URL") ? s3.at("FACESTATION_S3_URL") : ""};
}

// The PostgreSQL server's URL (database `postgres`), with PGPASSFILE set for libpq.
inline std::string pg_admin_url() {
    const auto pg = read_env_file(cluster()["FACESTATION_PG_ENV"]);
    setenv("PGPASSFILE", pg.at("PGPASSFILE").c_str(), 1);
    return pg.at("FACESTATION_PG_URL");
}

// A fresh database for one test, dropped when it goes out of scope.
class ScratchDatabase {
public:
    ScratchDatabase() {
        static std::atomic<int> counter{0};
        admin_url_ = pg_admin_url();
        name_ = "fleet_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
        pqxx::connection admin(admin_url_);
        pqxx::nontransaction tx(admin);
        tx.exec("DROP DATABASE IF EXISTS " + name_);
        tx.exec("CREATE DATABASE " + name_);
        url_ = admin_url_.substr(0, admin_url_.rfind('/')) + "/" + name_;
    }
    ~ScratchDatabase() {
        try {
            pqxx::connection admin(admin_url_);
            pqxx::nontransaction tx(admin);
            tx.exec("DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
        } catch (...) {
        }
    }
    ScratchDatabase(const ScratchDatabase&) = delete;
    ScratchDatabase& operator=(const ScratchDatabase&) = delete;
    const std::string& url() const { return url_; }

private:
    std::string admin_url_, name_, url_;
};

// The object store of the fixture's gateway, with the credentials from its s3.env.
inline fleet::ObjectStoreConfig object_store_config(const std::string& bucket = "fleet-tests") {
    const auto s3_env = cluster()["FACESTATION_S3_ENV"];
    const auto s3 = read_env_file(s3_env);
    fleet::ObjectStoreConfig config;
    config.endpoint = s3.at("FACESTATION_S3_URL");
    config.bucket = bucket;
    config.credentials = fleet::s3_credentials_from(s3_env);
    return config;
}

// Removes `key`'s entry from `bucket`'s index on the fixture's gateway (the omap of the bucket's index
// shards, with the rados tool and the cluster's admin key), leaving the object readable by GET and
// HEAD but missing from the listing: the state an OSD stopped in the middle of a PUT can leave. False
// when no index object of the bucket was found or a tool failed.
inline bool remove_index_entry(const std::string& bucket, const std::string& key) {
    const std::string admin = "-c '" + cluster()["FACESTATION_CEPH_DIR"] + "/ceph.conf' -n client.admin";
    const std::string script =
        "set -e; id=$(timeout 60 radosgw-admin " + admin + " bucket stats --bucket='" + bucket +
        "' | python3 -c 'import json,sys; print(json.load(sys.stdin)[\"id\"])'); n=0; "
        "for o in $(timeout 60 rados " + admin + " -p default.rgw.buckets.index ls); do case \"$o\" in "
        "\".dir.$id\"|\".dir.$id\".[0-9]*) timeout 60 rados " + admin +
        " -p default.rgw.buckets.index rmomapkey \"$o\" '" + key + "'; n=$((n+1));; esac; done; [ \"$n\" -gt 0 ]";
    const pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/bash", "bash", "-c", script.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    int status = 0;
    return pid > 0 && waitpid(pid, &status, 0) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace facestation::fleet_test
