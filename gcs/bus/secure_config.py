"""zenoh configurations for a secured bus: mutual TLS and access control, for one mission.

Every session proves who it is with a certificate of the mission's CA (mutual TLS: a session
without one is not let in), and the router's access control, by the certificate's common name,
lets each agent put only on its own aircraft's keys (`<prefix>/agent/<name>/**`: its state and
its status) and only the supervisor (and operators) query anything: the agents' order keys and
the operator command key. Every admitted session may subscribe, declare queryables and
liveliness tokens (an agent's says it flies its aircraft: gcs.bus.supervision.who_flies),
reply, and receive. These are zenoh's own configuration
files (JSON, which is JSON5), passed with `--zenoh-config`; `gcs bus-config` writes them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from gcs.bus.payload import check_agent_name

SUPERVISOR_CN = "supervisor"
OPERATOR_CN = "operator"
_SERVING = ["declare_subscriber", "declare_queryable", "reply", "liveliness_token",
            "declare_liveliness_subscriber", "liveliness_query"]  # fmt: skip


def _tls(ca: Path, cert: Path, key: Path, side: str) -> dict[str, Any]:
    return {"transport": {"link": {"tls": {
        "root_ca_certificate": str(ca), f"{side}_certificate": str(cert), f"{side}_private_key": str(key),
        "enable_mtls": True, "verify_name_on_connect": True,
    }}}}  # fmt: skip


def client_config(ca: Path, cert: Path, key: Path, password: tuple[str, str] | None = None) -> dict[str, Any]:
    """An agent's, the supervisor's or an operator's: who it is, and the CA it trusts;
    `password`: (user, password) when the router also asks for one."""
    config = _tls(ca, cert, key, "connect")
    if password is not None:
        config["transport"]["auth"] = {"usrpwd": {"user": password[0], "password": password[1]}}
    return config


def read_users(path: Path) -> dict[str, str]:
    """A zenoh user dictionary (`user:password` per line), readable by its owner only."""
    if path.stat().st_mode & 0o077:
        raise PermissionError(f"{path}: others may read these passwords: chmod 600 {path}")
    users = {}
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        user, sep, password = line.partition(":")
        if not line.strip():
            continue
        if not sep or not user or not password:
            raise ValueError(f"{path}:{n}: expected user:password")
        users[user] = password
    return users


def router_config(
    prefix: str, aircraft: Iterable[str], ca: Path, cert: Path, key: Path, acl: bool = True,
    users: Path | None = None,
) -> dict[str, Any]:  # fmt: skip
    """The router's: its certificate, the CA its clients' certificates must come from, (unless
    `acl` is False) the access control above for these aircraft, and with `users` (a zenoh user
    dictionary file) a password asked of every session besides its certificate."""
    config = _tls(ca, cert, key, "listen")
    if users is not None:
        config["transport"]["auth"] = {"usrpwd": {"dictionary_file": str(users)}}
    if acl:
        config["access_control"] = access_control(prefix, aircraft)
    return config


def access_control(prefix: str, aircraft: Iterable[str]) -> dict[str, Any]:
    names = [check_agent_name(n) for n in aircraft]
    everything = [f"{prefix}/**"]
    rules: list[dict[str, Any]] = [
        {"id": "serve", "messages": _SERVING, "flows": ["ingress", "egress"], "permission": "allow",
         "key_exprs": everything},
        {"id": "deliver", "messages": ["put", "query"], "flows": ["egress"], "permission": "allow",
         "key_exprs": everything},
        {"id": "command", "messages": ["query"], "flows": ["ingress"], "permission": "allow",
         "key_exprs": everything},
    ]  # fmt: skip
    # One subject per identity, each in the policies that apply to it.
    supervisors = {"id": "supervisors", "cert_common_names": [SUPERVISOR_CN, OPERATOR_CN]}
    subjects: list[dict[str, Any]] = [supervisors]
    policies: list[dict[str, Any]] = [
        {"id": "supervisors", "rules": ["command"], "subjects": ["supervisors"]}
    ]
    for name in names:
        rules.append({"id": f"own-{name}", "messages": ["put"], "flows": ["ingress"], "permission": "allow",
                      "key_exprs": [f"{prefix}/agent/{name}/**"]})  # fmt: skip
        subjects.append({"id": f"agent-{name}", "cert_common_names": [name]})
        policies.append({"id": f"agent-{name}", "rules": [f"own-{name}"], "subjects": [f"agent-{name}"]})
    everyone = [subject["id"] for subject in subjects]
    policies.append({"id": "everyone", "rules": ["serve", "deliver"], "subjects": everyone})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}  # fmt: skip


def write_configs(
    prefix: str,
    aircraft: Iterable[str],
    ca: Path,
    certs: Path,
    out: Path,
    acl: bool = True,
    users: Path | None = None,
) -> list[Path]:
    """One configuration per role into `out`: router.json5 (its certificate `certs/router.pem`
    and key `certs/router.key`), and supervisor, operator and each aircraft's, for every
    certificate and key present in `certs` as NAME.pem and NAME.key; with `users`, each role's
    password from it (user = the role's name). Paths are written absolute, files mode 600."""
    passwords = {} if users is None else read_users(users)
    names = list(aircraft)
    missing = [
        f"{n}.{ext}"
        for n in ("router", *names)
        for ext in ("pem", "key")
        if not (certs / f"{n}.{ext}").is_file()
    ]
    if not ca.is_file():
        missing.insert(0, str(ca))
    if missing:
        raise FileNotFoundError(f"{certs}: missing {', '.join(missing)}")
    out.mkdir(parents=True, exist_ok=True)
    ca, certs = ca.resolve(), certs.resolve()
    dictionary = None if users is None else users.resolve()
    router = router_config(prefix, names, ca, certs / "router.pem", certs / "router.key", acl, dictionary)
    configs = {"router": router}
    for role in (*names, SUPERVISOR_CN, OPERATOR_CN):
        if (certs / f"{role}.pem").is_file() and (certs / f"{role}.key").is_file():
            if users is not None and role not in passwords:
                raise ValueError(f"{users}: no password for {role}")
            password = None if users is None else (role, passwords[role])
            configs[role] = client_config(ca, certs / f"{role}.pem", certs / f"{role}.key", password)
    written = []
    for role, config in configs.items():
        path = out / f"{role}.json5"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)  # it may hold a password
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            file.write(json.dumps(config, indent=2) + "\n")
        written.append(path)
    return written
