// Reader of the robot file of the C++ API (robot_file.hpp; the format: parallel_ctc/hotpath/native/robot_file.py).
#include "robot_file.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace pctc {

namespace {
const char* MAGIC = "parallel_ctc robot file";
}

RobotFile::RobotFile(const std::string& p) : path(p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open robot file '" + p + "' (write it with: parallel-ctc export ROBOT --native FILE)");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  const size_t first = text.find('\n');
  if (first == std::string::npos || text.compare(0, first, MAGIC) != 0)
    throw std::runtime_error("'" + p + "' is not a parallel_ctc robot file (first line '" + std::string(MAGIC) +
                             "' missing; write it with: parallel-ctc export ROBOT --native FILE)");
  size_t pos = first + 1;
  while (pos < text.size()) {
    const size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) throw std::runtime_error("robot file '" + p + "' is truncated (a record header without payload)");
    std::istringstream head(text.substr(pos, eol - pos));
    std::string key;
    char type = 0;
    long long count = -1;
    head >> key >> type >> count;
    if (key.empty() || (type != 's' && type != 'd' && type != 'i') || count < 0)
      throw std::runtime_error("robot file '" + p + "' is damaged: bad record header '" + text.substr(pos, eol - pos) + "'");
    pos = eol + 1;
    FileRecord r;
    r.type = type;
    if (type == 's') {
      if (pos + size_t(count) >= text.size() + 1 || pos + size_t(count) > text.size())
        throw std::runtime_error("robot file '" + p + "' is truncated in record '" + key + "'");
      r.s = text.substr(pos, size_t(count));
      pos += size_t(count) + 1;  // the newline after the payload
    } else {
      size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      const char* c = text.c_str() + pos;
      const char* stop = text.c_str() + end;
      for (long long k = 0; k < count; ++k) {
        char* next = nullptr;
        if (type == 'd') r.d.push_back(std::strtod(c, &next));
        else r.i.push_back(std::strtoll(c, &next, 10));
        if (next == c || next > stop)
          throw std::runtime_error("robot file '" + p + "' is damaged: record '" + key + "' holds fewer than " +
                                   std::to_string(count) + " numbers");
        c = next;
      }
      pos = end + 1;
    }
    rec_[key] = std::move(r);
  }
  if (!has("format")) throw std::runtime_error("robot file '" + p + "' has no format record");
  const long long version = get("format", 'i').i.at(0);
  if (version != 1)
    throw std::runtime_error("robot file '" + p + "' is of format version " + std::to_string(version) +
                             ", this library reads version 1: export it again with this parallel_ctc "
                             "(parallel-ctc export ROBOT --native FILE)");
}

const FileRecord& RobotFile::get(const std::string& key, char type) const {
  auto it = rec_.find(key);
  if (it == rec_.end())
    throw std::runtime_error("robot file '" + path + "' lacks the record '" + key +
                             "' (written by another version? export it again)");
  if (it->second.type != type)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has type " + it->second.type +
                             ", expected " + type);
  return it->second;
}

const std::string& RobotFile::str(const std::string& key) const { return get(key, 's').s; }

const std::vector<double>& RobotFile::dbl(const std::string& key, long size) const {
  const auto& d = get(key, 'd').d;
  if (size >= 0 && long(d.size()) != size)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has " + std::to_string(d.size()) +
                             " values, expected " + std::to_string(size));
  return d;
}

IVec RobotFile::ints(const std::string& key, long size) const {
  const auto& v = get(key, 'i').i;
  if (size >= 0 && long(v.size()) != size)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has " + std::to_string(v.size()) +
                             " values, expected " + std::to_string(size));
  return IVec(v.begin(), v.end());
}

Vec RobotFile::vec(const std::string& key, long size) const {
  const auto& d = dbl(key, size);
  return Eigen::Map<const Vec>(d.data(), Eigen::Index(d.size()));
}

std::vector<IVec> RobotFile::ragged(const std::string& key) const {
  const IVec len = ints(key + ".len");
  const IVec all = ints(key);
  std::vector<IVec> out;
  size_t o = 0;
  for (int l : len) {
    if (l < 0 || o + size_t(l) > all.size())
      throw std::runtime_error("robot file '" + path + "': record '" + key + "' does not match its lengths");
    out.emplace_back(all.begin() + long(o), all.begin() + long(o) + l);
    o += size_t(l);
  }
  if (o != all.size()) throw std::runtime_error("robot file '" + path + "': record '" + key + "' does not match its lengths");
  return out;
}

}  // namespace pctc
