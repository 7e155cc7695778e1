// Internal to processing/: the little-endian writer and bounds-checked reader behind the trained
// models' binary blobs (reconstruction.cpp, landmark_model.cpp), and a PCA space's layout in them.
// A reader that runs past the end, or meets a size that cannot fit, throws Error(kCorrupt) naming the
// model, so a damaged catalogue row is a clear error and never an out-of-bounds read.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/processing/pca.h"

namespace facestation::processing::blob {

struct Writer {
    std::string out;
    template <typename T>
    void pod(T v) {
        out.append(reinterpret_cast<const char*>(&v), sizeof(T));
    }
    void str(const std::string& s) {
        pod<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
        out += s;
    }
    template <typename M>
    void mat(const M& m) {
        pod<std::int64_t>(m.rows());
        pod<std::int64_t>(m.cols());
        for (Eigen::Index r = 0; r < m.rows(); ++r)
            for (Eigen::Index c = 0; c < m.cols(); ++c) pod(m(r, c));
    }
    void ints(const std::vector<int>& v) {
        pod<std::int64_t>(static_cast<std::int64_t>(v.size()));
        for (int x : v) pod<std::int32_t>(x);
    }
};

struct Reader {
    const std::string& in;
    std::size_t at = 0;
    const char* what = "model";  // named in the error
    [[noreturn]] void bad() const { throw_error(ErrorCode::kCorrupt, std::string(what) + ": truncated or malformed blob"); }
    template <typename T>
    T pod() {
        if (at + sizeof(T) > in.size()) bad();
        T v;
        std::memcpy(&v, in.data() + at, sizeof(T));
        at += sizeof(T);
        return v;
    }
    std::string str() {
        const auto n = pod<std::uint32_t>();
        if (n > in.size() - at) bad();
        std::string s = in.substr(at, n);
        at += n;
        return s;
    }
    template <typename M>
    void mat(M& m) {
        const auto r = pod<std::int64_t>(), c = pod<std::int64_t>();
        if (r < 0 || c < 0 || static_cast<std::size_t>(r * c) * sizeof(typename M::Scalar) > in.size() - at) bad();
        if ((M::RowsAtCompileTime != Eigen::Dynamic && r != M::RowsAtCompileTime) ||
            (M::ColsAtCompileTime != Eigen::Dynamic && c != M::ColsAtCompileTime))
            bad();
        m.resize(r, c);
        for (Eigen::Index i = 0; i < r; ++i)
            for (Eigen::Index j = 0; j < c; ++j) m(i, j) = pod<typename M::Scalar>();
    }
    std::vector<int> ints() {
        const auto n = pod<std::int64_t>();
        if (n < 0 || static_cast<std::size_t>(n) * 4 > in.size() - at) bad();
        std::vector<int> v(static_cast<std::size_t>(n));
        for (auto& x : v) x = pod<std::int32_t>();
        return v;
    }
};

inline void write_pca(Writer& w, const PcaSpace& p) {
    w.mat(p.mean);
    w.mat(p.basis);
    w.mat(p.stddev);
    w.mat(p.variance_explained);
}
inline void read_pca(Reader& r, PcaSpace& p) {
    r.mat(p.mean);
    r.mat(p.basis);
    r.mat(p.stddev);
    r.mat(p.variance_explained);
}

}  // namespace facestation::processing::blob
