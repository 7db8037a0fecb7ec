"""Name lookup (Modelica §5.3): lexical scopes outward, then imports, then the library roots.

A class is known by a `ClassRef`: its definition, its full dotted name, the
class it is nested in (its lexical parent) and, for a package stored as a
folder, that folder. `ClassWorld` holds the classes of the files being
compiled and reads library files on first use, one name at a time (MLS §13.4):
a top-level name `P` is `ROOT/P.mph|.mo` or `ROOT/P/package.mph|.mo`, a member
`X` of a folder package is `P/X.mph|.mo` or `P/X/package.mph|.mo`. So a model
that uses one class of a large library parses the files on the path to that
class and nothing else. A compiled file with `within A.B;` is class `A.B.X`;
its library root is found from its folders when they are named `A/B/`.

A first name `n` is looked up in each enclosing class from the innermost out:
its nested classes and components (inherited ones included), then its imports
(`import A.B.C;` binds `C`, `import X = A.B;` binds `X`, `import A.B.*;`
tries `A.B.n`, `import A.B.{C, D};` binds `C` and `D`). Then come the
top-level classes of the compiled files, then the library. The remaining parts
of a dotted name are members of what the first part found. An unknown name is
an `EN001` error with the closest existing names as suggestions; a library
file that does not hold the class its name promises is `EN004`, one whose
`within` clause does not name its folder's package `EN005`.
"""

from __future__ import annotations

import difflib
import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..lang import ast, limits
from ..lang.diagnostics import CompileError, Diagnostic, Note
from ..lang.source import Span
from ..library import ClassFile, find_class_file, folder_entries, library_roots, root_of, top_level_names

BUILTIN_TYPES = ("Real", "Integer", "Boolean", "String")
"""Predefined types (Modelica §4.9); they have no `ClassDef`."""


@dataclass(frozen=True, eq=False)
class ClassRef:
    """A class definition in its lexical context."""

    cdef: ast.ClassDef | None
    """The definition; None for a predefined type."""
    full_name: str
    """Dotted name from the top, e.g. `Electrical.Resistor`."""
    parent: "ClassRef | None" = None
    """The enclosing class (lexical parent), None at the top."""
    folder: Path | None = field(default=None, compare=False)
    """The folder of a package stored as `folder/package.mph`: its other classes are files there."""
    seen_from: "ClassRef | None" = field(default=None, compare=False)
    """For a class inherited by another (`Water` extending `PartialMedium` inherits its functions):
    the inheriting class, where its names are looked up before its own enclosing classes, so the
    constants the inheriting class modified are the ones it reads (MLS 5.6.1, 7.2)."""

    @property
    def name(self) -> str:
        """The last part of the full name."""
        return self.full_name.rsplit(".", 1)[-1]

    @property
    def is_builtin(self) -> bool:
        """Whether this is `Real`, `Integer`, `Boolean` or `String`."""
        return self.cdef is None

    @property
    def restriction(self) -> str:
        """`model`, `connector`, ... (`type` for predefined types)."""
        return "type" if self.cdef is None else self.cdef.restriction

    def elements(self) -> tuple:
        """The elements of a long class body, () for short and predefined classes."""
        if self.cdef is None or not isinstance(self.cdef.body, ast.LongClassBody):
            return ()
        return self.cdef.body.elements

    def scopes(self):
        """This class and its lexical parents, innermost first."""
        scope: ClassRef | None = self
        while scope is not None:
            yield scope
            scope = scope.parent


BUILTINS = {name: ClassRef(None, name) for name in BUILTIN_TYPES}


@dataclass(frozen=True)
class Found:
    """The result of looking up a first name: a class or a component declaration."""

    cls: ClassRef | None = None
    """The class found, or None."""
    component: ast.Component | None = None
    """The component found (a constant of a package, say), or None."""
    owner: ClassRef | None = None
    """The class declaring `component`."""
    literal: object = None
    """An enumeration literal (`symbolic.EnumLiteral`) when the name is one."""


class ClassWorld:
    """All classes reachable from the compiled files and the library roots (library files read on use)."""

    def __init__(self, modules: list[ast.Module], libs: list[str] | None = None) -> None:
        self.roots: list[Path] = library_roots(list(libs or []))
        self.top: dict[str, ClassRef] = {}
        self.module_classes: list[ClassRef] = []
        """The classes of the compiled files, in file order (the candidates for the default model)."""
        self.files: dict[str, str] = {}
        """Every file read (compiled or library) -> the sha256 of its bytes (the cache's dependencies)."""
        self.top_files: dict[str, tuple[tuple[str, ...], bool]] = {}
        """Top-level names looked up in the library roots -> (files seen in root order up to the one
        used, whether one was used); the cache checks that the same lookup gives the same file."""
        self._library: dict[str, ClassRef | None] = {}
        self._members: dict[tuple[int, str], object] = {}
        """Memo of member and first-name lookups, keyed by (id(class), name)."""
        self._visiting: set[int] = set()
        self._parsed: dict[Path, ast.Module] = {}
        for module in modules:
            self._register(module)
        for module in modules:
            self.module_classes += [self._module_ref(cdef, module) for cdef in module.classes]

    def _register(self, module: ast.Module) -> None:
        """Note a compiled file (so a library lookup reaching it reuses this parse) and its library root."""
        path = Path(module.file)
        if not path.is_file():
            return  # parsed from a string
        self._parsed[path.resolve()] = module
        self.files[str(path.resolve())] = hashlib.sha256(path.read_bytes()).hexdigest()
        if module.within is not None and module.within.parts:
            root = root_of(path, tuple(p.name for p in module.within.parts))
            if root is not None and root not in self.roots:
                self.roots.insert(0, root)

    def _module_ref(self, cdef: ast.ClassDef, module: ast.Module) -> ClassRef:
        """The ClassRef of a class of a compiled file: top-level, or a member of its `within` package."""
        path = Path(module.file)
        folder = path.resolve().parent if path.stem == "package" and path.resolve().parent.name == cdef.name \
            else None
        if module.within is None or not module.within.parts:
            ref = ClassRef(cdef, cdef.name, None, folder)
            self.top.setdefault(cdef.name, ref)
            return ref
        parent = self.resolve_class(tuple(p.name for p in module.within.parts), None, span=module.within.span)
        ref = ClassRef(cdef, f"{parent.full_name}.{cdef.name}", parent, folder)
        self._members[(id(parent), cdef.name)] = Found(cls=ref)  # this file wins over the library's copy
        return ref

    # ------------------------------------------------------------ top level

    def top_level(self, name: str) -> ClassRef | None:
        """A top-level class: from the compiled files, else loaded from the library roots."""
        if name in self.top:
            return self.top[name]
        if name in BUILTINS:
            return BUILTINS[name]
        if name not in self._library:
            self._library[name] = self._load_top_level(name)
        return self._library[name]

    def _load_top_level(self, name: str) -> ClassRef | None:
        """Top-level class `name` from the first root holding a file for it that is not `within` a package."""
        seen: list[str] = []
        for root in self.roots:
            found = find_class_file(root, name)
            if found is None:
                continue
            seen.append(str(found.path))
            module = self._parse(found.path)
            if module.within is not None and module.within.parts:
                continue  # a class of some package, lying in a folder that is also a root
            self.top_files[name] = (tuple(seen), True)
            return self._file_class(module, name, None, found, one_class=False)
        self.top_files[name] = (tuple(seen), False)
        return None

    def _parse(self, path: Path) -> ast.Module:
        """The parsed library file (once per world), its digest noted."""
        key = path.resolve()
        if key not in self._parsed:
            from ..lang.parser import parse  # the parser is only needed for library files

            try:
                data = path.read_bytes()
            except OSError as exc:
                raise CompileError([Diagnostic("EP000", f"cannot read `{path}`: {exc.strerror or exc}")]) from None
            self.files[str(key)] = hashlib.sha256(data).hexdigest()
            self._parsed[key] = parse(data, str(path))
        return self._parsed[key]

    def _file_class(self, module: ast.Module, name: str, parent: ClassRef | None, found: ClassFile,
                    one_class: bool = True) -> ClassRef:
        """The class `name` that library file `found` must define (EN004 when it does not)."""
        matches = [c for c in module.classes if c.name == name]
        others = [c for c in module.classes if c.name != name]
        if not matches or (one_class and others):
            defined = ", ".join(f"`{c.name}`" for c in module.classes)
            where = others[0].span if others else module.span
            raise CompileError([Diagnostic(
                "EN004", f"`{found.path.name}` must define exactly the class `{name}` "
                f"(a library file holds one class, named as the file; MLS §13.4.2), it defines {defined}",
                where)])
        full = name if parent is None else f"{parent.full_name}.{name}"
        return ClassRef(matches[0], full, parent, found.folder)

    def _folder_member(self, package: ClassRef, name: str) -> ClassRef | None:
        """Class `name` stored as a file (or sub-folder) in the folder of `package`, else None."""
        found = find_class_file(package.folder, name)
        if found is None:
            return None
        module = self._parse(found.path)
        within = module.within.dotted if module.within is not None else ""
        if within != package.full_name:
            span = module.within.span if module.within is not None else _file_start(module)
            raise CompileError([Diagnostic(
                "EN005", f"`{found.path.name}` lies in the folder of package `{package.full_name}` "
                f"and must start with `within {package.full_name};` (MLS §13.4.2), "
                + (f"it says `within {within};`" if module.within is not None else "it has no `within`"),
                span)])
        return self._file_class(module, name, package, found)

    # ------------------------------------------------------------ members

    def member(self, cls: ClassRef, name: str) -> Found | None:
        """Element `name` of class `cls`: a nested class or a component, inherited ones included."""
        key = (id(cls), name)
        if key not in self._members:
            self._members[key] = self._find_member(cls, name)
        return self._members[key]

    def _find_member(self, cls: ClassRef, name: str) -> Found | None:
        literals = cls.cdef.body.literals if cls.cdef is not None and isinstance(cls.cdef.body, ast.ShortClassBody) \
            else ()
        if name in literals:
            from .symbolic import EnumLiteral  # symengine is not needed to find classes

            return Found(literal=EnumLiteral(cls.full_name, literals.index(name) + 1, name))
        base = self.short_base(cls)
        if base is not None:
            redeclared = _class_redeclaration(cls.cdef.body.modification, name)
            if redeclared is not None:  # `package P2 = P(redeclare model A = B)`: P2.A is B (MLS 7.3)
                return Found(cls=ClassRef(redeclared, f"{cls.full_name}.{name}", cls.parent))
            found = self.member(base, name) if not base.is_builtin else None
            if found is None:
                return None
            return self._seen_from(_modified_constant(found, cls.cdef.body.modification, cls.parent), cls)
        element = self._declared(cls).get(name)
        if isinstance(element, ast.ClassDef):
            return Found(cls=self.nested(cls, element))
        if isinstance(element, ast.Component):
            return Found(component=element, owner=cls)
        if cls.folder is not None:
            stored = self._folder_member(cls, name)
            if stored is not None:
                return Found(cls=stored)
        if id(cls) in self._visiting:
            return None  # an extends cycle; instantiation reports it with the chain
        if len(self._visiting) >= limits.current().extends_depth:
            raise extends_too_deep(cls, limits.current().extends_depth)
        self._visiting.add(id(cls))
        try:
            for element in self._declared(cls)["#extends"]:
                if isinstance(element, ast.Extends):
                    base_cls = self.resolve_base(element, cls, quiet=True)
                    found = self.member(base_cls, name) if base_cls is not None else None
                    redeclared = _class_redeclaration(element.modification, name) if found is not None else None
                    if redeclared is not None:  # `extends A(redeclare function f1 = f2)`: f1 is f2 here
                        return Found(cls=ClassRef(redeclared, f"{cls.full_name}.{name}", cls))
                    if found is not None:
                        return self._seen_from(_modified_constant(found, element.modification, cls), cls)
        finally:
            self._visiting.discard(id(cls))
        return None

    def _seen_from(self, found: Found, cls: ClassRef) -> Found:
        """An inherited class as `cls` sees it (`ClassRef.seen_from`); one object per pair."""
        if found.cls is None or found.cls.cdef is None:
            return found
        key = (id(cls), "^", id(found.cls))
        if key not in self._members:
            inherited = found.cls
            self._members[key] = Found(cls=ClassRef(inherited.cdef, f"{cls.full_name}.{inherited.name}",
                                                    inherited.parent, inherited.folder, seen_from=cls))
        return self._members[key]

    def _declared(self, cls: ClassRef) -> dict:
        """Classes and components declared directly in `cls` by name (first wins), and its extends."""
        key = (id(cls), "#declared")
        if key not in self._members:
            table: dict = {"#extends": []}
            for element in cls.elements():
                if isinstance(element, (ast.ClassDef, ast.Component)):
                    table.setdefault(element.name, element)
                elif isinstance(element, ast.Extends):
                    table["#extends"].append(element)
            self._members[key] = table
        return self._members[key]

    def nested(self, cls: ClassRef, cdef: ast.ClassDef) -> ClassRef:
        """The ClassRef of class `cdef` nested in `cls` (one object per definition)."""
        key = (id(cls), "#" + cdef.name)
        if key not in self._members:
            self._members[key] = Found(cls=ClassRef(cdef, f"{cls.full_name}.{cdef.name}", cls))
        return self._members[key].cls

    def short_base(self, cls: ClassRef) -> ClassRef | None:
        """The base class of a short class definition (`type V = Real(...)`), else None."""
        if cls.cdef is None or not isinstance(cls.cdef.body, ast.ShortClassBody):
            return None
        return self.resolve_class_ref(cls.cdef.body.base, cls.parent, span=cls.cdef.body.base.span)

    # ------------------------------------------------------------ lookup

    def lookup_first(self, name: str, lexical: ClassRef | None) -> Found | None:
        """The innermost element called `name` seen from class `lexical`, then imports, then the top (cached)."""
        key = (id(lexical), "?" + name)
        if key not in self._members:
            self._members[key] = self._lookup_first(name, lexical)
        return self._members[key]

    def _lookup_first(self, name: str, lexical: ClassRef | None) -> Found | None:
        if name in BUILTINS:  # reserved: a class of that name is an error (restrictions, EI020)
            return Found(cls=BUILTINS[name])
        for scope in lexical.scopes() if lexical is not None else ():
            found = self.member(scope, name) if scope.cdef is not None else None
            if found is not None:
                return found
            found = self._through_imports(scope, name)
            if found is not None:
                return found
            found = self.member(scope.seen_from, name) if scope.seen_from is not None else None
            if found is not None:
                return found
            if scope.cdef is not None and scope.cdef.encapsulated:
                break  # MLS §5.3.1: lookup leaves an encapsulated class for the top level directly
        top = self.top_level(name)
        return Found(cls=top) if top is not None else None

    def _imports(self, scope: ClassRef) -> list[ast.Import]:
        key = (id(scope), "#imports")
        if key not in self._members:
            self._members[key] = [e for e in scope.elements() if isinstance(e, ast.Import)]
        return self._members[key]

    def _through_imports(self, scope: ClassRef, name: str) -> Found | None:
        """`name` through the imports of `scope` (MLS §13.2.1): qualified ones first, then unqualified."""
        imports = self._imports(scope)
        named = [e for e in imports if e.kind != "wildcard" and
                 (e.alias if e.kind == "alias" else e.name.parts[-1].name) == name]
        if len(named) > 1:
            raise _lookup_error("EN007", f"two imports bind the name `{name}` (MLS §13.2.1)", named[1].span,
                                Note("the other import", named[0].span))
        if named:
            return self._import_target(named[0])
        found = [(e, m) for e in imports if e.kind == "wildcard"
                 for m in [self._public_member(self._import_package(e), name)] if m is not None]
        if len({id(m.cls) if m.cls is not None else id(m.component) for _, m in found}) > 1:
            raise _lookup_error("EN007", f"`{name}` is found by two unqualified imports (MLS §13.2.1)",
                                found[1][0].span, Note("the other import", found[0][0].span))
        return found[0][1] if found else None

    def _import_target(self, element: ast.Import) -> Found:
        """What a qualified or renaming import names: a package, or a public element of a package."""
        parts = tuple(p.name for p in element.name.parts)
        if len(parts) == 1:
            return Found(cls=self.resolve_class(parts, None, span=element.span))
        package = self.resolve_class(parts[:-1], None, span=element.span)
        self._require_package(package, element)
        found = self.member(package, parts[-1])
        if found is None:
            raise self.unknown(parts[-1], element.span, package)
        if self._is_protected(package, parts[-1]):
            raise _lookup_error("EN006", f"`{element.name.dotted}` is protected and cannot be imported "
                                "(MLS §5.3.1)", element.span)
        return found

    def _import_package(self, element: ast.Import) -> ClassRef:
        package = self.resolve_class(tuple(p.name for p in element.name.parts), None, span=element.span)
        self._require_package(package, element)
        return package

    def _require_package(self, cls: ClassRef, element: ast.Import) -> None:
        if cls.restriction != "package":
            raise _lookup_error("EN007", f"`{cls.full_name}` is a {cls.restriction}, not a package: imports "
                                "take packages and their elements (MLS §13.2.1)", element.span)

    def _public_member(self, package: ClassRef, name: str) -> Found | None:
        """Member `name` of `package` if it is public (unqualified imports see only those)."""
        return None if self._is_protected(package, name) else self.member(package, name)

    def _is_protected(self, cls: ClassRef, name: str) -> bool:
        element = self._declared(cls).get(name)
        return element is not None and element.protected

    def check_composite(self, cls: ClassRef, name: str, span: Span | None) -> None:
        """The rules of looking up `name` inside class `cls` by a dotted name (MLS §5.3.2, §4.1).

        The class must not be partial and must be a package, or hold only classes and constants,
        unless the element is an encapsulated class; the element must be public.
        """
        if cls.cdef is None:
            return
        element = self._declared(cls).get(name)
        if element is not None and element.protected:
            raise _lookup_error("EN006", f"`{cls.full_name}.{name}` is protected: it can be used only inside "
                                f"`{cls.full_name}` (MLS §4.1)", span)
        if cls.cdef.partial:
            raise _lookup_error("EN007", f"`{cls.full_name}` is partial: names cannot be looked up in it "
                                "(MLS §5.3.2)", span)
        encapsulated = isinstance(element, ast.ClassDef) and element.encapsulated
        if cls.restriction != "package" and not encapsulated and not self._package_like(cls):
            raise _lookup_error("EN007", f"`{cls.full_name}` is a {cls.restriction} with variables, not a "
                                f"package: `{name}` can be looked up in it only if it is an encapsulated "
                                "class (MLS §5.3.2)", span)

    def _package_like(self, cls: ClassRef) -> bool:
        """Whether `cls` holds only classes and constants (it may then be used like a package)."""
        return all(e.prefix.variability == "constant" for e in cls.elements() if isinstance(e, ast.Component))

    def resolve_class(self, parts: tuple[str, ...], lexical: ClassRef | None,
                      span: Span | None = None, quiet: bool = False) -> ClassRef | None:
        """The class named by dotted `parts` seen from `lexical`; EN001 if unknown (None when `quiet`)."""
        found = self.lookup_first(parts[0], lexical)
        if found is None or found.cls is None:
            if quiet:
                return None
            raise self.unknown(parts[0], span, None, lexical)
        cls = found.cls
        for part in parts[1:]:
            member = self.member(cls, part)
            if member is None or member.cls is None:
                if quiet:
                    return None
                raise self.unknown(part, span, cls)
            if not quiet:
                self.check_composite(cls, part, span)
            cls = member.cls
        if not quiet:
            self.require_supported(cls, span)
        return cls

    def require_supported(self, cls: ClassRef, use: Span | None = None) -> None:
        """Raise the EP014 errors of constructs outside the subset written in `cls`, now that it is used.

        The parser attaches them to their class instead of refusing the file
        (`ast.ClassDef.unsupported`), so only a class a model needs is refused.
        """
        if cls.cdef is None or not cls.cdef.unsupported:
            return
        notes = (Note(f"`{cls.full_name}` is used here", use),) if use is not None else ()
        raise CompileError([replace(d, notes=d.notes + notes) for d in cls.cdef.unsupported])

    def resolve_base(self, element: ast.Extends, cls: ClassRef, quiet: bool = False) -> ClassRef | None:
        """The base class of `extends` clause `element` of class `cls`.

        Its first name is looked up among the classes declared in `cls` itself (not the
        inherited ones, which would make the lookup depend on its own result), then outward
        from the enclosing class (MLS §5.6.1).
        """
        ref = element.base
        if element.inherited:
            return self._inherited_class(cls, ref, quiet)
        local = None if ref.is_global else self._declared(cls).get(ref.parts[0].name)
        if not isinstance(local, ast.ClassDef):
            return self.resolve_class_ref(ref, cls.parent or cls, element.base.span, quiet)
        found = self.nested(cls, local)
        for part in ref.parts[1:]:
            member = self.member(found, part.name)
            if member is None or member.cls is None:
                if quiet:
                    return None
                raise self.unknown(part.name, ref.span, found)
            found = member.cls
        if not quiet:
            self.require_supported(found, ref.span)
        return found

    def _inherited_class(self, cls: ClassRef, ref: ast.ComponentRef, quiet: bool) -> ClassRef | None:
        """The base of class extends `cls` (`model extends M`): the class `M` that the class enclosing
        `cls` inherits from one of its bases (MLS 7.3.1)."""
        parent = cls.parent
        for element in self._declared(parent)["#extends"] if parent is not None else ():
            base = self.resolve_base(element, parent, quiet=True)
            found = self.member(base, ref.parts[0].name) if base is not None else None
            if found is not None and found.cls is not None:
                return found.cls
        if quiet:
            return None
        raise CompileError([Diagnostic("EI033", f"`{cls.cdef.restriction} extends {ref.dotted}`: no base class "
                                       f"of `{parent.full_name if parent else cls.full_name}` has a class "
                                       f"`{ref.dotted}` to extend (MLS 7.3.1)", ref.span)])

    def resolve_class_ref(self, ref: ast.ComponentRef, lexical: ClassRef | None,
                          span: Span | None = None, quiet: bool = False) -> ClassRef | None:
        """`resolve_class` for a type name written as a ComponentRef (a leading dot starts at the top)."""
        parts = tuple(p.name for p in ref.parts)
        return self.resolve_class(parts, None if ref.is_global else lexical, span or ref.span, quiet)

    # ------------------------------------------------------------ suggestions

    def unknown(self, name: str, span: Span | None, within: ClassRef | None = None,
                lexical: ClassRef | None = None, extra: list[str] | tuple = ()) -> CompileError:
        """The EN001 error for unknown `name`, suggesting the closest visible names.

        A class that holds a construct outside the subset gets that error
        instead (an enumeration's literals are unknown because the enumeration is).
        """
        if within is not None:
            self.require_supported(within, span)
        where = f" in `{within.full_name}`" if within is not None else ""
        candidates = self.candidates(within, lexical) + list(extra)
        suggestions = closest(name, candidates)
        notes = (Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?"),) if suggestions else ()
        return CompileError([Diagnostic("EN001", f"unknown name `{name}`{where}", span, notes)])

    def candidates(self, within: ClassRef | None, lexical: ClassRef | None) -> list[str]:
        """Names a user might have meant: members of `within`, or what is visible from `lexical`."""
        if within is not None:
            return [f"{within.full_name}.{n}" for n in self.member_names(within)]
        names: list[str] = []
        for scope in lexical.scopes() if lexical is not None else ():
            names += self.member_names(scope)
        names += sorted(self.top) + list(BUILTIN_TYPES)
        for package in self.library_packages():
            names.append(package.full_name)
            names += [f"{package.full_name}.{n}" for n in self.member_names(package)]
        return names

    def member_names(self, cls: ClassRef) -> list[str]:
        """Names of the classes and components declared directly in `cls` (and stored in its folder)."""
        names = [e.name for e in cls.elements() if isinstance(e, (ast.ClassDef, ast.Component))]
        if cls.folder is not None:
            names += [n for n in folder_entries(cls.folder) if n not in names]
        return names

    def library_packages(self) -> list[ClassRef]:
        """Every top-level class found in the library roots (for suggestions only)."""
        packages = []
        for name in top_level_names(self.roots):
            try:
                cls = self.top_level(name)
            except CompileError:
                continue  # a broken library file must not hide the user's own error
            if cls is not None:
                packages.append(cls)
        return packages


def extends_cycle(cls: ClassRef, world: ClassWorld) -> Diagnostic | None:
    """EI001 naming the chain when the `extends` clauses from `cls` come back to a class on the way.

    An iterative depth-first walk (the chains can be as long as the extends limit) that resolves
    base names quietly: an unknown base is reported later, where it is used.
    """
    path: list[ClassRef] = []
    pending: list[tuple[ClassRef, int]] = [(cls, 0)]
    done: set[int] = set()
    while pending:
        current, depth = pending.pop()
        del path[depth:]
        if any(c is current for c in path):
            names = " -> ".join(c.full_name for c in path[path.index(current):] + [current])
            return Diagnostic("EI001", f"extends cycle: {names}", current.cdef.span if current.cdef else None)
        if id(current) in done or depth >= limits.current().extends_depth:
            continue
        done.add(id(current))
        path.append(current)
        for element in current.elements():
            if isinstance(element, ast.Extends):
                base = world.resolve_class_ref(element.base, current.parent or current, quiet=True)
                if base is not None and base.cdef is not None:
                    pending.append((base, depth + 1))
    return None


def extends_too_deep(cls: ClassRef, depth: int) -> CompileError:
    """EI001 for a chain of more than `depth` base classes, at the class where it passed the limit."""
    return CompileError([Diagnostic(
        "EI001", f"the `extends` chain through `{cls.full_name}` is more than {depth} classes deep",
        cls.cdef.span if cls.cdef is not None else None,
        (Note("MPH_MAX_EXTENDS_DEPTH raises the limit"),))])


def _lookup_error(code: str, message: str, span: Span | None, *notes: Note) -> CompileError:
    return CompileError([Diagnostic(code, message, span, tuple(notes))])


def _file_start(module: ast.Module) -> Span:
    """The first character of a file (where a missing clause should be)."""
    return Span(module.file, 1, 1, 1, 2)


def closest(name: str, candidates: list[str], count: int = 3) -> list[str]:
    """The candidates whose last part is closest to `name` (difflib ratio >= 0.6), best first."""
    seen: dict[str, float] = {}
    for candidate in candidates:
        last = candidate.rsplit(".", 1)[-1]
        score = max(difflib.SequenceMatcher(None, name.lower(), last.lower()).ratio(),
                    difflib.SequenceMatcher(None, name.lower(), candidate.lower()).ratio())
        if score >= 0.6 and score > seen.get(candidate, 0.0):
            seen[candidate] = score
    ranked = sorted(seen.items(), key=lambda item: (-item[1], len(item[0]), item[0]))
    return [candidate for candidate, _ in ranked[:count]]


def _modified_constant(found: Found, modification: ast.Modification | None, scope: ClassRef | None) -> Found:
    """An inherited constant as a class sees it: `extends P(x = 1.4)` or `package Q = P(x = 1.4)` gives
    `x` that value, written (and so evaluated) in `scope` (MLS 7.2: the modification of an extends
    clause or a short class applies to the inherited element)."""
    if found.component is None or modification is None:
        return found
    for argument in modification.arguments:
        if isinstance(argument, ast.ElementModification) and argument.name == (found.component.name,) \
                and argument.modification is not None and argument.modification.binding is not None:
            binding = ast.Modification(binding=argument.modification.binding, span=argument.span)
            return replace(found, component=replace(found.component, modification=binding), owner=scope)
    return found


def _class_redeclaration(modification: ast.Modification | None, name: str) -> ast.ClassDef | None:
    """The class `name` redeclared in `modification` (of a short class or an extends clause), if any."""
    for argument in modification.arguments if modification is not None else ():
        if isinstance(argument, ast.Redeclaration) and isinstance(argument.element, ast.ClassDef) \
                and argument.element.name == name:
            return argument.element
    return None
