-- The Lua side of rtpy's sandbox. Run once per scene with `host`, a table of
-- Python callbacks. Returns the environment the scene runs in: only what a scene
-- needs (gr, safe standard libraries, old-Lua names, require and io.open of files
-- beside the scene). The real os, io, debug, package and load stay out of reach.
local host = ...
local real_load, getinfo = load, debug.getinfo
local select, error, setmetatable, type = select, error, setmetatable, type

-- A chunk's file name in full (short_src cuts long paths to "...tail").
local function source_name(info)
  if info.source:sub(1, 1) == "@" then return info.source:sub(2) end
  return info.short_src
end

-- Where the scene called us from, for era evidence ("hier.lua:12").
local function caller(level)
  local info = getinfo(level + 1, "Sl")
  return info and (source_name(info) .. ":" .. info.currentline) or "?"
end

-- A name for a message on one line, escaped as Python's repr escapes a string (the
-- Python side's names come that way): a backslash doubled, "\n", "\t", "\r", other
-- control bytes as "\x01". (Python's one_line escapes what is left, e.g. U+2028.)
local named_escapes = {["\\"] = "\\\\", ["\n"] = "\\n", ["\t"] = "\\t", ["\r"] = "\\r"}
local function escaped(value)
  return (tostring(value):gsub("[%c\\]", function(c)
    return named_escapes[c] or string.format("\\x%02x", c:byte())
  end))
end

-- Text Python can read: a byte that is not UTF-8 becomes its escape ("bad \xff"), so
-- that a message keeps its line instead of failing to reach Python at all.
local function as_text(s)
  local parts, i = {}, 1
  while true do
    local n, bad = utf8.len(s, i)
    if n then parts[#parts + 1] = s:sub(i); return table.concat(parts) end
    parts[#parts + 1] = s:sub(i, bad - 1) .. string.format("\\x%02x", s:byte(bad))
    i = bad + 1
  end
end

-- What Python's splitlines breaks a line at (lupa turns each into "\n"), but "\n"
-- itself, which ends the message's first line as a scene means it to.
local line_breaks = {["\r"] = "\\r", ["\v"] = "\\x0b", ["\f"] = "\\x0c", ["\x1c"] = "\\x1c",
                     ["\x1d"] = "\\x1d", ["\x1e"] = "\\x1e", ["\u{85}"] = "\\x85",
                     ["\u{2028}"] = "\\u2028", ["\u{2029}"] = "\\u2029"}
local function unbroken(s)
  return (as_text(s):gsub("[\r\v\f\x1c-\x1e]", line_breaks):gsub("\u{85}", line_breaks)
                    :gsub("\u{2028}", line_breaks):gsub("\u{2029}", line_breaks))
end

local function copy(t)
  local c = {}
  for k, v in pairs(t) do c[k] = v end
  return c
end

-- Python objects reach Lua wrapped in a table, so that methods and errors go
-- through the wrappers below (Lua never touches a Python attribute).
local metatables = {}
local function wrap(kind, obj)
  if kind == nil then return obj end
  return setmetatable({_py = obj}, metatables[kind])
end

local function checked(ok, kind, obj, ...)
  -- level 3: the scene's line that called the gr function or method
  if not ok then error(kind, 3) end
  return wrap(kind, obj)
end

local gr = {}
for _, name in ipairs(host.gr_names) do
  gr[name] = function(...)
    local result = checked(host.call_gr(name, caller(2), ...))
    return result
  end
end
setmetatable(gr, {__index = function(_, name)
  error("gr." .. escaped(name) .. " is not a function rtpy knows (see docs/lua-api.md)", 2)
end})

for kind, names in pairs(host.method_names) do
  local methods = {}
  for _, name in ipairs(names) do
    methods[name] = function(self, ...)
      -- (a ':' call passes the object itself; one of another kind, e.g. m.set_texture(node),
      -- would reach another kind's Python object)
      if type(self) ~= "table" or self._py == nil or getmetatable(self) ~= metatables[kind] then
        error(kind .. ":" .. name .. " must be called with ':' (obj:" .. name .. "(...))", 2)
      end
      local result = checked(host.call_method(kind, name, self._py, ...))
      return result
    end
  end
  metatables[kind] = {
    __index = function(_, key)
      local m = methods[key]
      if m == nil then error(kind .. " has no method '" .. escaped(key) .. "'", 2) end
      return m
    end,
    __tostring = function(self) return kind end,
  }
end

-- A read-only file over the lines of a file beside the scene (readobj.lua).
local function open_lines(lines)
  local i = 0
  local f = {}
  function f:lines()
    return function() i = i + 1; return lines[i] end
  end
  function f:read(fmt)
    fmt = fmt or "l"
    if type(fmt) == "string" then fmt = fmt:gsub("^%*", "") end
    if fmt == "a" then
      local rest = {}
      for j = i + 1, #lines do rest[#rest + 1] = lines[j] end
      i = #lines
      return table.concat(rest, "\n")
    elseif fmt == "l" or fmt == "L" then
      i = i + 1
      return lines[i]
    elseif fmt == "n" then
      i = i + 1
      return lines[i] and tonumber(lines[i])
    end
    error("file:read: format " .. tostring(fmt) .. " is not supported", 2)
  end
  function f:close() return true end
  return f
end

local io_sandbox = {
  open = function(name, mode)
    local lines, message = host.read_lines(name, mode, caller(2))
    if lines == nil then return nil, message end
    return open_lines(lines)
  end,
  write = function(...) host.print(...) end,
}
io_sandbox.lines = function(name)
  local f, message = io_sandbox.open(name)
  if f == nil then error(message, 2) end
  return f:lines()
end

local env = {
  assert = assert, error = error, ipairs = ipairs, next = next, pairs = pairs,
  pcall = pcall, select = select, tonumber = tonumber, tostring = tostring,
  type = type, xpcall = xpcall, setmetatable = setmetatable,
  getmetatable = getmetatable, rawget = rawget, rawset = rawset,
  rawequal = rawequal, rawlen = rawlen, collectgarbage = collectgarbage, _VERSION = _VERSION,
  string = copy(string), table = copy(table), math = copy(math),
  coroutine = copy(coroutine), utf8 = copy(utf8),
  os = {time = os.time, clock = os.clock, date = os.date},
  io = io_sandbox,
  print = function(...) host.print(...) end,
  gr = gr,
}
env._G = env

-- What a scene reaches for and may not have says why, instead of "attempt to
-- call a nil value". Other undefined globals stay nil, as in plain Lua.
local function refuse(prefix, why)
  return {__index = function(_, key)
    error(prefix .. escaped(key) .. " is not available to scenes: " .. why, 2)
  end}
end
setmetatable(env.os, refuse("os.", "a scene cannot run programs or change files"))
setmetatable(env.io, refuse("io.", "a scene may only read files beside itself, with io.open"))
local run_files = "a scene may only load Lua files beside itself, with require('name')"
local denied = {
  dofile = run_files, loadfile = run_files, package = run_files,
  debug = "the debug library could reach outside the sandbox",
  python = "Python objects are not reachable from a scene",
  Python = "Python objects are not reachable from a scene",
}
setmetatable(env, {__index = function(_, key)
  local why = denied[key]
  if why then error(tostring(key) .. " is not available to scenes: " .. why, 2) end
end})

-- Old Lua (5.0/5.1) names that 2005-era scenes use; each is evidence of the era.
local real_unpack, real_gmatch = table.unpack, string.gmatch
env.unpack = function(...)
  host.evidence("2005", "unpack()", caller(2))
  return real_unpack(...)
end
env.table.unpack = function(...)
  host.evidence("2015", "table.unpack()", caller(2))
  return real_unpack(...)
end
env.string.gfind = function(...)
  host.evidence("2005", "string.gfind()", caller(2))
  return real_gmatch(...)
end
env.table.getn = function(t) return #t end
env.math.mod = math.fmod
env.math.pow = function(x, y) return x ^ y end
env.loadstring = function(chunk, name) return real_load(chunk, name, "t", env) end
env.load = function(chunk, name, mode, e) return real_load(chunk, name, "t", e or env) end

-- require('name') runs name.lua from the scene's folder, once.
-- A module whose chunk is still on the stack is being loaded: requiring it again is a
-- cycle. (One that failed before, its error caught by pcall, is not: it loads again.)
local loaded = {}
local function running(chunkname)
  local level = 2
  while true do
    local info = getinfo(level, "S")
    if info == nil then return false end
    if info.source == chunkname then return true end
    level = level + 1
  end
end
env.require = function(name)
  if type(name) ~= "string" then error("require: the module name must be a string", 2) end
  if loaded[name] ~= nil then return loaded[name] end
  local source, chunkname = host.read_module(name)
  if source == nil then error(chunkname, 2) end
  if running(chunkname) then
    error("require('" .. escaped(name) .. "'): '" .. escaped(name) .. "' is still loading (modules that "
          .. "require each other, or a module that requires itself)", 2)
  end
  local chunk, message = real_load(source, chunkname, "t", env)
  if chunk == nil then error(unbroken(message), 0) end
  local result = chunk(name)
  if result == nil then result = true end
  loaded[name] = result
  return result
end

-- The scene's (or a required module's) line nearest the top of the stack: the
-- first frame whose chunk came from a file ("@path").
local function scene_line(level)
  while true do
    local info = getinfo(level, "Sl")
    if info == nil then return nil end
    if info.source:sub(1, 1) == "@" and info.currentline > 0 then
      return source_name(info) .. ":" .. info.currentline
    end
    level = level + 1
  end
end

-- A message raised in a chunk of loadstring or load ('[string "..."]:2: ...', or
-- '(load):1:' for one made by a function) is prefixed with the scene's line that ran
-- the chunk. Which frame raised it decides, not the text: the first that is neither C
-- nor this prelude (whose gr wrappers raise on their caller's behalf).
local PRELUDE = getinfo(1, "S").source
local function raised_in_a_file(level)
  while true do
    local info = getinfo(level, "S")
    if info == nil then return true end
    if info.what ~= "C" and info.source ~= PRELUDE then
      return info.source:sub(1, 1) == "@"
    end
    level = level + 1
  end
end

local function in_scene(message)
  if raised_in_a_file(3) then return message end
  local at = scene_line(3)
  if at == nil or message:sub(1, #at + 1) == at .. ":" then return message end
  return at .. ": " .. message
end

-- An error raised by Python (not by a gr check, which are Lua strings with the
-- line already) carries no position: note where the scene was so Python can say.
-- A scene's error(value) of another kind (a table, nil, a number) has none either:
-- it becomes a message with the line, as Lua's own interpreter words it.
local function locate(e)
  local kind = type(e)
  if kind == "string" then return in_scene(unbroken(e)) end
  if kind == "userdata" and host.is_exception(e) then  -- raised by Python
    host.note_where(scene_line(2))
    return e
  end
  local meta = kind ~= "userdata" and getmetatable(e)
  local text = (kind == "number" or (meta and meta.__tostring)) and tostring(e)
               or ("(error object is a " .. kind .. " value)")
  return (scene_line(2) or "?") .. ": " .. unbroken(text)
end

-- Run the scene itself: syntax errors come back as (nil, message).
local function run(source, chunkname)
  local chunk, message = real_load(source, chunkname, "t", env)
  if chunk == nil then error(unbroken(message), 0) end
  local ok, e = xpcall(chunk, locate)
  if not ok then error(e, 0) end
end

return run
