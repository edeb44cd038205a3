// The robot file of the C++ API (parallel_ctc/hotpath/native/robot_file.py writes it): records
// "<key> <type> <count>\n<payload>\n" after the line "parallel_ctc robot file"; read at load time
// (this reader allocates and throws std::runtime_error naming the file and the record).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "api.hpp"

namespace pctc {

struct FileRecord {
  char type = 0;  // 's', 'd' or 'i'
  std::string s;
  std::vector<double> d;
  std::vector<long long> i;
};

class RobotFile {
 public:
  explicit RobotFile(const std::string& path);  // reads and parses the whole file
  bool has(const std::string& key) const { return rec_.count(key) > 0; }
  const std::string& str(const std::string& key) const;
  // the doubles of `key`; with size >= 0, exactly that many (else an error naming the record)
  const std::vector<double>& dbl(const std::string& key, long size = -1) const;
  IVec ints(const std::string& key, long size = -1) const;
  Vec vec(const std::string& key, long size = -1) const;
  // per-item lists stored as key.len + key (concatenated)
  std::vector<IVec> ragged(const std::string& key) const;
  std::string path;

 private:
  const FileRecord& get(const std::string& key, char type) const;
  std::map<std::string, FileRecord> rec_;
};

}  // namespace pctc
