// PX4 ULog message parser, second part: the data section (spec "Data Section"): subscriptions
// and their flattened formats, logged data, logged strings, dropouts and the other messages a
// data section may hold.
#include "ulog_internal.hpp"

namespace rb::alog::ulog::detail {
namespace {

std::uint64_t decodeU64(const std::uint8_t* p, BaseType t) {
  switch (t) {
    case BaseType::UInt64: case BaseType::Int64: return rd64(p);
    case BaseType::UInt32: case BaseType::Int32: return rdT<std::uint32_t>(p);
    case BaseType::UInt16: case BaseType::Int16: return rd16(p);
    case BaseType::UInt8: case BaseType::Int8: case BaseType::Bool: case BaseType::Char: return p[0];
    case BaseType::Float: return std::uint64_t(std::max(0.0f, rdT<float>(p)));
    case BaseType::Double: return std::uint64_t(std::max(0.0, rdT<double>(p)));
  }
  return 0;
}

}  // namespace

/// Flattens a format (spec "Format Definition": nested types, arrays); false with err set if a
/// nested type is not defined or the nesting is too deep (a recursive definition).
bool Parser::flatten(const std::string& type_name, const std::string& prefix, int depth, std::uint32_t* offset,
                     std::vector<FlatField>* out, std::string* err) {
  if (depth > kMaxNesting) {
    *err = "nesting deeper than " + std::to_string(kMaxNesting) + " levels at '" + type_name + "' (recursive format?)";
    return false;
  }
  auto it = formats_.find(type_name);
  if (it == formats_.end()) {
    *err = depth == 0 ? "format '" + type_name + "' not defined"
                      : "nested type '" + type_name + "' (field '" + prefix.substr(0, prefix.size() - 1) + "') not defined";
    return false;
  }
  for (const FormatField& f : it->second.fields) {
    BaseType bt;
    const bool base = parseBaseType(f.type, &bt);
    for (int i = 0; i < f.array_size; ++i) {
      std::string nm = prefix + f.name;
      if (f.array_size > 1) nm += "[" + std::to_string(i) + "]";
      if (base) {
        FlatField ff;
        ff.padding = f.name.rfind("_padding", 0) == 0;
        ff.name = std::move(nm);
        ff.type = bt;
        ff.offset = *offset;
        *offset += std::uint32_t(baseTypeSize(bt));
        out->push_back(std::move(ff));
      } else if (!flatten(f.type, nm + ".", depth + 1, offset, out, err)) {
        return false;
      }
      if (*offset > 65535 || out->size() > 65535) {
        *err = "format '" + type_name + "' larger than any ULog message";
        return false;
      }
    }
  }
  return true;
}

// Spec "Subscription Message" (A): uint8 multi_id, uint16 msg_id, char message_name[].
void Parser::subscription(const std::uint8_t* p, std::size_t n, std::uint64_t off) {
  if (n < 4) {
    warn(off, "add-logged-message too short (" + std::to_string(n) + " bytes), skipped");
    return;
  }
  Subscription sub;
  sub.multi_id = p[0];
  sub.msg_id = rd16(p + 1);
  sub.name = utf8Clean(p + 3, n - 3);
  sub.offset = off;
  std::string err;
  std::uint32_t size = 0;
  if (flatten(sub.name, "", 0, &size, &sub.fields, &err)) {
    sub.valid = true;
    sub.size_full = size;
    // PX4 does not log trailing padding (pyulog drops trailing padding fields).
    std::uint32_t end = 0;
    for (const FlatField& f : sub.fields)
      if (!f.padding) end = std::max(end, f.offset + std::uint32_t(baseTypeSize(f.type)));
    sub.size_min = end;
    for (const FlatField& f : sub.fields)
      if (f.name == "timestamp") {
        sub.timestamp_offset = f.offset;
        sub.timestamp_type = f.type;
        break;
      }
  } else {
    sub.fields.clear();
    warn(off, "add-logged-message '" + sub.name + "' (msg_id " + std::to_string(sub.msg_id) + ", multi_id " +
                  std::to_string(sub.multi_id) + "): " + err + "; its data messages are skipped");
  }
  sub.index = s_.subscriptions.size();
  const std::int32_t si = std::int32_t(s_.subscriptions.size());
  s_.subscriptions.push_back(std::move(sub));
  const bool want = v_.onSubscription(s_.subscriptions.back());
  want_.push_back(want ? 1 : 0);
  slot_[s_.subscriptions.back().msg_id] = si;
  unknown_warned_[s_.subscriptions.back().msg_id] = 0;
}

// Spec "Data Section". limit: stop before any message that would end beyond it.
void Parser::readData(std::uint64_t limit) {
  const std::uint64_t file_end = r_.size();
  for (;;) {
    const std::uint64_t off = r_.pos();
    if (off >= limit) return;
    const std::uint8_t* h = r_.need(kMsgHeader);
    if (!h || off + kMsgHeader > limit) {
      if (limit == file_end && off < file_end) {
        warn(off, "truncated message header at the end of the file, 3 bytes expected, " + std::to_string(file_end - off) + " left");
        s_.truncated = true;
      }
      return;
    }
    const std::uint16_t size = rd16(h);
    const std::uint8_t type = h[2];
    const std::uint64_t end = off + kMsgHeader + size;
    if (end > limit) {
      if (limit == file_end) {
        if (!truncatedOrDamaged(off, type, size, "the data")) return;
        continue;
      }
      return;  // crosses an appended offset: dropped, as pyulog
    }
    const std::uint8_t* m = r_.need(kMsgHeader + size);
    const std::uint8_t* p = m + kMsgHeader;
    if (type == 'D')
      dataMessage(p, size, off, limit);
    else
      otherMessage(type, p, size, off, limit);
  }
}

// Spec "Logged Data Message": uint16 msg_id, uint8 data[]. Skips the message (or resyncs after
// a damaged one) and hands a well-sized one of a wanted subscription to the visitor.
void Parser::dataMessage(const std::uint8_t* p, std::uint16_t size, std::uint64_t off, std::uint64_t limit) {
  const std::uint8_t type = 'D';
  if (size < 2) {
    resync(off, type, size, limit, "the data");
    return;
  }
  const std::uint16_t id = rd16(p);
  const std::int32_t si = slot_[id];
  if (si < 0) {
    if (!nextPlausible(kMsgHeader + size, limit)) {  // the size is probably damaged too
      resync(off, type, size, limit, "the data");
      return;
    }
    r_.skip(kMsgHeader + size);
    if (!unknown_warned_[id]) {
      unknown_warned_[id] = 1;
      warn(off, "data message for msg_id " + std::to_string(id) + " without subscription, skipped (further ones silently)");
    }
    return;
  }
  Subscription& sub = s_.subscriptions[std::size_t(si)];
  const std::uint32_t n = size - 2u;
  if (!sub.valid) {
    r_.skip(kMsgHeader + size);
    return;
  }
  if (n < sub.size_min || n > sub.size_full) {
    if (!nextPlausible(kMsgHeader + size, limit)) {
      resync(off, type, size, limit, "the data");
      return;
    }
    r_.skip(kMsgHeader + size);
    warn(off, "data message of '" + sub.name + "' has " + std::to_string(n) + " bytes, " +
                  std::to_string(sub.size_min) + " expected; skipped");
    return;
  }
  const std::uint64_t ts = sub.timestamp_offset >= 0 ? decodeU64(p + 2 + sub.timestamp_offset, sub.timestamp_type) : 0;
  if (sub.count == 0) sub.t_first_us = ts;
  sub.t_last_us = ts;
  ++sub.count;
  if (ts > s_.last_timestamp_us) s_.last_timestamp_us = ts;
  if (want_[std::size_t(si)]) v_.onData(sub, p + 2, n, ts);
  r_.skip(kMsgHeader + size);
}

// A data-section message other than D: resyncs if its header is damaged, else interprets it
// and skips it by its size.
void Parser::otherMessage(std::uint8_t type, const std::uint8_t* p, std::uint16_t size, std::uint64_t off,
                          std::uint64_t limit) {
  // Other messages: a header whose successor is not believable is damaged (its size is wrong).
  const bool sane = isKnownType(type) || (type >= 'A' && type <= 'Z' && size > 0 && size <= 10000);
  pending_id_ = type == 'A' && size >= 3 ? std::int32_t(rd16(p + 1)) : -1;
  const bool next_ok = sane && nextPlausible(kMsgHeader + size, limit);
  pending_id_ = -1;
  if (!next_ok) {
    resync(off, type, size, limit, "the data");
    return;
  }
  p = r_.need(kMsgHeader + size) + kMsgHeader;  // the look-ahead may have moved the buffer
  switch (type) {
    case 'A': subscription(p, size, off); break;
    case 'R':
      // Spec "Unsubscription Message": uint16 msg_id.
      if (size >= 2) {
        const std::uint16_t id = rd16(p);
        if (slot_[id] >= 0) s_.subscriptions[std::size_t(slot_[id])].removed = true;
        slot_[id] = -1;
        v_.onRemove(id);
      }
      break;
    case 'L': case 'C': loggedString(type, p, size, off); break;
    case 'S': ++s_.sync_count; v_.onSync(off); break;
    case 'O': {
      // Spec "Dropout Message": uint16 duration in ms.
      if (size >= 2) {
        Dropout d;
        d.duration_ms = rd16(p);
        d.timestamp_us = s_.last_timestamp_us;
        d.offset = off;
        v_.onDropout(d);
      }
      break;
    }
    case 'I': case 'M': case 'P': case 'Q': keyValueMessage(type, p, size, off, true); break;
    case 'F': format(p, size, off); break;  // not expected here, but harmless
    case 'B': warn(off, "flag bits message in the data section, ignored"); break;
    default:
      // Spec: unknown message types are skipped by their size (a newer logger may add some).
      warn(off, "unknown message type " + typeLetter(type) + ", " + std::to_string(size) + " bytes skipped");
      break;
  }
  r_.skip(kMsgHeader + size);
}

// Spec "Logged String Message": uint8 log_level, uint64 timestamp, char message[];
// "Tagged Logged String Message": uint8 log_level, uint16 tag, uint64 timestamp, message.
void Parser::loggedString(std::uint8_t type, const std::uint8_t* p, std::uint16_t size, std::uint64_t off) {
  const std::size_t hdr = type == 'L' ? 9 : 11;
  if (size < hdr) {
    warn(off, std::string("logged string message ") + char(type) + " too short, skipped");
    return;
  }
  LoggedString ls;
  ls.level = p[0];
  ls.tag = type == 'L' ? -1 : int(rd16(p + 1));
  ls.timestamp_us = rd64(p + hdr - 8);
  ls.text = utf8Clean(p + hdr, size - hdr);
  ls.offset = off;
  v_.onLogged(ls);
}

}  // namespace rb::alog::ulog::detail
