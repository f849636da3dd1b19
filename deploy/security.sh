#!/usr/bin/env bash
# Creates everything Skyforge's secure mode (DDS Security: builtin.PKI-DH authentication,
# builtin.Access-Permissions access control, builtin.AES-GCM-GMAC encryption) needs, with
# openssl only (no network):
#
#   deploy/security.sh OUT_DIR [--actors N] [--revoke-actor K]... [--revoke NAME]...
#                      [--days N] [--domains MIN-MAX] [--org NAME]
#
#   --actors N         one identity per actor: actor_0/ .. actor_<N-1>/ (CN=skyforge-actor-<id>),
#                      so one actor's key can be revoked without re-keying the others. Without
#                      it (and with no actor_<id>/ in OUT_DIR yet) every actor shares actor/.
#   --revoke-actor K   revoke actor K's identity (same as --revoke actor_K)
#   --revoke NAME      revoke the identity in OUT_DIR/NAME (actor_<id>, or replay, learner,
#                      actor, monitor): its certificate's serial goes into identity_crl.pem and
#                      its files move to revoked/NAME.<serial>/ (key deleted). A role gets a
#                      new identity at once (so does actor/, unless OUT_DIR has per-actor
#                      identities); actor_<id> gets one when --actors covers <id> (revoke and
#                      re-issue: --revoke-actor K --actors N).
#                      Nobody else is re-keyed. Copy identity_crl.pem to every host and restart
#                      every process: Fast DDS reads it when a process starts (docs/DEPLOY.md).
#   --days N           validity of the CA and identity certificates, of the permissions and of
#                      identity_crl.pem (default 3650)
#   --domains MIN-MAX  DDS domain ids the governance and permissions cover (default 0-232: all)
#   --org NAME         O= of every subject (default Skyforge)
#
# Layout of OUT_DIR (what a process needs: the shared files plus its identity's directory;
# `--security OUT_DIR` on each process, `deploy/launch.sh --secure OUT_DIR`):
#   identity_ca.pem, permissions_ca.pem   CA certificates (ECDSA P-256)
#   governance.xml, governance.p7s        domain rule + topic rules, and the S/MIME-signed copy
#   identity_crl.pem                      revoked identities (only once one is revoked), signed
#                                         by the identity CA; every process loads it
#   ROLE/cert.pem, ROLE/key.pem           identity of ROLE (replay, learner, actor, monitor),
#                                         subject CN=skyforge-ROLE,O=ORG
#   actor_<id>/cert.pem, key.pem          identity of actor <id> (--actors), CN=skyforge-actor-<id>:
#                                         the actor with that id uses it when it exists, else actor/
#   ROLE/permissions.xml, .p7s            what ROLE may publish and subscribe, and the signed copy
#                                         (in each actor_<id>/ too, for its subject)
#   revoked/                              the revoked identities' certificates and permissions
#   private/                              the CA private keys and the revocation database (mode
#                                         0700): keep them off the hosts that run Skyforge;
#                                         every other file is public except */key.pem
# Two CAs: one signs identities, the other signs governance and permissions (directly: the CA
# is the S/MIME signer, hence digitalSignature in its key usage), so neither key can stand in
# for the other.
#
# Idempotent: existing CAs and identities are kept while they are valid, belong together, are
# not revoked and are not about to expire (within 1 day); the documents and identity_crl.pem
# are rewritten and re-signed only when their content changes or (the list) it nears its next
# update. Delete OUT_DIR (or one identity directory) to start over.
set -euo pipefail

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "${BASH_SOURCE[0]}"; }
die() { echo "security.sh: $*" >&2; exit 2; }

out="" days=3650 dmin=0 dmax=232 org="Skyforge" n_actors=""
revoke=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --actors) n_actors="${2:?--actors needs a value}"; shift 2 ;;
    --revoke-actor) [[ "${2:-}" =~ ^[0-9]{1,3}$ ]] && (( 10#$2 <= 255 )) || die "--revoke-actor needs an actor id 0..255, got '${2:-}'"
                    revoke+=("actor_$((10#$2))"); shift 2 ;;
    --revoke) revoke+=("${2:?--revoke needs an identity name}"); shift 2 ;;
    --days) days="${2:?--days needs a value}"; shift 2 ;;
    --domains) [[ "${2:-}" =~ ^([0-9]+)-([0-9]+)$ ]] || die "--domains must be MIN-MAX, e.g. 0-232"
               dmin="${BASH_REMATCH[1]}" dmax="${BASH_REMATCH[2]}"; shift 2 ;;
    --org) org="${2:?--org needs a value}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) [[ -z "$out" ]] || die "more than one OUT_DIR ('$out', '$1')"; out="$1"; shift ;;
  esac
done
[[ -n "$out" ]] || { usage >&2; die "no OUT_DIR given"; }
[[ "$days" =~ ^[0-9]+$ && "$days" -ge 1 && "$days" -le 36500 ]] || die "--days must be 1..36500, got '$days'"
(( dmin <= dmax && dmax <= 232 )) || die "--domains must satisfy 0 <= MIN <= MAX <= 232, got $dmin-$dmax"
[[ "$org" =~ ^[A-Za-z0-9\ ._-]+$ ]] || die "--org may hold letters, digits, space, '.', '_', '-' only"
# 256: the actor ids deploy/launch.sh starts (--actors 1..256).
[[ -z "$n_actors" || ( "$n_actors" =~ ^[0-9]+$ && "$n_actors" -ge 1 && "$n_actors" -le 256 ) ]] ||
  die "--actors must be 1..256, got '$n_actors'"
for n in "${revoke[@]}"; do
  [[ "$n" =~ ^(replay|learner|actor|monitor|actor_(0|[1-9][0-9]*))$ ]] ||
    die "--revoke: '$n' is no identity (expected actor_<id>, replay, learner, actor or monitor)"
done
command -v openssl >/dev/null || die "openssl not found (apt-get install openssl)"

mkdir -p "$out" || die "cannot create '$out'"
out="$(cd "$out" && pwd)"
mkdir -p "$out/private" && chmod 700 "$out/private"
crl="$out/identity_crl.pem" crldb="$out/private/identity_crl_db"
ossl() {  # openssl with its output shown only on failure
  local log
  log="$(openssl "$@" 2>&1)" || { echo "$log" >&2; die "openssl $1 failed"; }
}

# ---- certificates ----
valid_cert() {  # valid_cert CERT [CA]: parses, not expiring within a day, signed by CA, not revoked
  [[ -s "$1" ]] || return 1
  openssl x509 -in "$1" -noout -checkend 86400 >/dev/null 2>&1 || return 1
  [[ $# -lt 2 ]] && return 0
  if [[ -s "$crl" ]]; then
    openssl verify -CAfile "$2" -CRLfile "$crl" -crl_check "$1" >/dev/null 2>&1
  else
    openssl verify -CAfile "$2" "$1" >/dev/null 2>&1
  fi
}
key_matches() {  # key_matches CERT KEY
  [[ -s "$2" ]] || return 1
  [[ "$(openssl x509 -in "$1" -noout -pubkey 2>/dev/null)" == "$(openssl pkey -in "$2" -pubout 2>/dev/null)" ]]
}
new_key() { (umask 077; ossl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1"); }
serial() { echo "0x$(openssl rand -hex 8)"; }

make_ca() {  # make_ca NAME CN
  local cert="$out/$1.pem" key="$out/private/$1.key"
  if valid_cert "$cert" && key_matches "$cert" "$key"; then echo "kept    $cert"; return; fi
  new_key "$key"
  ossl req -x509 -new -key "$key" -sha256 -days "$days" -set_serial "$(serial)" -subj "/O=$org/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" -out "$cert"
  echo "created $cert"
  return 0
}
identity_ca_new=0
if ! { valid_cert "$out/identity_ca.pem" && key_matches "$out/identity_ca.pem" "$out/private/identity_ca.key"; }; then
  identity_ca_new=1
fi
make_ca identity_ca "Skyforge Identity CA"
make_ca permissions_ca "Skyforge Permissions CA"

# ---- revocation ----
# The revocation database is openssl ca's (an index of revoked serials); identity_crl.pem is
# generated from it and signed by the identity CA. A new identity CA invalidates every old
# certificate anyway, so its database and list start empty.
if [[ $identity_ca_new -eq 1 ]]; then rm -rf "$crldb" "$crl"; fi
mkdir -p "$crldb"
[[ -f "$crldb/index.txt" ]] || : > "$crldb/index.txt"
[[ -f "$crldb/crlnumber" ]] || echo 01 > "$crldb/crlnumber"
echo "unique_subject = no" > "$crldb/index.txt.attr"  # actor_1 revoked, re-issued, revoked again
printf '[ ca ]\ndefault_ca = skyforge\n[ skyforge ]\ndatabase = %s\ncrlnumber = %s\ndefault_md = sha256\n' \
  "$crldb/index.txt" "$crldb/crlnumber" > "$crldb/ca.cnf"
ca_cmd() { ossl ca -config "$crldb/ca.cnf" -cert "$out/identity_ca.pem" -keyfile "$out/private/identity_ca.key" -batch "$@"; }
revoked_serial() { awk -F'\t' -v s="$1" '$1 == "R" && $4 == s { f = 1 } END { exit !f }' "$crldb/index.txt"; }
for n in "${revoke[@]}"; do
  d="$out/$n"
  if [[ ! -s "$d/cert.pem" ]]; then
    compgen -G "$out/revoked/$n.*" >/dev/null && { echo "kept    $n (revoked before)"; continue; }
    die "--revoke $n: no identity $d/cert.pem"
  fi
  sn="$(openssl x509 -in "$d/cert.pem" -noout -serial | cut -d= -f2)"
  # A certificate the identity CA did not sign (a stale copy) needs no entry: nobody accepts it.
  if openssl verify -CAfile "$out/identity_ca.pem" "$d/cert.pem" >/dev/null 2>&1 && ! revoked_serial "$sn"; then
    ca_cmd -revoke "$d/cert.pem"
  fi
  mkdir -p "$out/revoked/$n.$sn"
  mv -f "$d/cert.pem" "$out/revoked/$n.$sn/"
  for f in permissions.xml permissions.p7s; do [[ -f "$d/$f" ]] && mv -f "$d/$f" "$out/revoked/$n.$sn/"; done
  rm -rf "$d"  # the key: whoever holds a copy holds a revoked identity
  echo "revoked $n (serial $sn): $out/revoked/$n.$sn"
done
# The list is (re)signed when it does not hold exactly the database's revoked serials (one was
# just added, or an earlier run stopped in between), does not verify against the identity CA,
# or its next update is within a day: past it OpenSSL refuses every certificate ("CRL has
# expired"), so no process could start or authenticate anyone.
crl_signed=0
if grep -q '^R' "$crldb/index.txt"; then
  db_serials="$(awk -F'\t' '$1 == "R" { print $4 }' "$crldb/index.txt" | sort -u)"
  crl_serials="$(openssl crl -in "$crl" -noout -text 2>/dev/null | awk '/Serial Number:/ { print $3 }' | sort -u || true)"
  crl_next="$(openssl crl -in "$crl" -noout -nextupdate 2>/dev/null | cut -d= -f2 || true)"
  if [[ "$db_serials" != "$crl_serials" || -z "$crl_next" ]] ||
     ! openssl crl -in "$crl" -noout -CAfile "$out/identity_ca.pem" >/dev/null 2>&1 ||
     [[ $(( $(date -u -d "$crl_next" +%s) - $(date -u +%s) )) -lt 86400 ]]; then
    ca_cmd -gencrl -crldays "$days" -out "$crl.tmp"
    mv "$crl.tmp" "$crl"
    crl_signed=1
    echo "signed  $crl"
  else
    echo "kept    $crl"
  fi
fi

# ---- identities ----
# The roles, every actor_<id>/ already there, actor_0 .. actor_<N-1> (--actors N), and the
# shared actor/ when it exists or OUT_DIR has no per-actor identities (the layout without
# --actors). Existing ones stay so that lowering --actors re-keys nobody.
ids=(replay learner monitor)
for d in "$out"/actor_*; do [[ -d "$d" && "${d##*/}" =~ ^actor_[0-9]+$ ]] && ids+=("${d##*/}"); done
if [[ -n "$n_actors" ]]; then
  for (( a = 0; a < n_actors; a++ )); do [[ -d "$out/actor_$a" ]] || ids+=("actor_$a"); done
fi
per_actor=0
for d in "${ids[@]}" "$out"/revoked/actor_*; do [[ "${d##*/}" =~ ^actor_[0-9]+ ]] && per_actor=1; done
if [[ -d "$out/actor" || $per_actor -eq 0 ]]; then ids+=(actor); fi
if [[ -d "$out/actor" && $per_actor -eq 1 ]]; then
  echo "security.sh: warning: the shared actor/ identity is still there next to per-actor ones: whoever holds it" \
       "can join as any actor; revoke it (--revoke actor) once every actor runs with its own" >&2
fi
cn_of() { if [[ "$1" =~ ^actor_([0-9]+)$ ]]; then echo "skyforge-actor-${BASH_REMATCH[1]}"; else echo "skyforge-$1"; fi; }
role_of() { if [[ "$1" == actor_* ]]; then echo actor; else echo "$1"; fi; }

for r in "${ids[@]}"; do
  d="$out/$r"
  mkdir -p "$d"
  if [[ $identity_ca_new -eq 0 ]] && valid_cert "$d/cert.pem" "$out/identity_ca.pem" && key_matches "$d/cert.pem" "$d/key.pem"; then
    echo "kept    $d/cert.pem"
    continue
  fi
  new_key "$d/key.pem"
  ossl req -new -key "$d/key.pem" -subj "/O=$org/CN=$(cn_of "$r")" -out "$d/cert.csr"
  printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$d/cert.ext"
  ossl x509 -req -in "$d/cert.csr" -CA "$out/identity_ca.pem" -CAkey "$out/private/identity_ca.key" \
    -set_serial "$(serial)" -days "$days" -sha256 -extfile "$d/cert.ext" -out "$d/cert.pem"
  rm -f "$d/cert.csr" "$d/cert.ext"
  echo "created $d/cert.pem"
done

# ---- documents ----
# Writes FILE.xml from stdin and signs it into FILE.p7s, unless both exist, the XML is the same
# and the signature still verifies against the permissions CA.
write_signed() {  # write_signed BASE (BASE.xml, BASE.p7s)
  local xml="$1.xml" p7s="$1.p7s" tmp
  tmp="$(mktemp "$1.XXXXXX")"
  cat > "$tmp"
  if [[ -s "$p7s" ]] && cmp -s "$tmp" "$xml" &&
     openssl smime -verify -in "$p7s" -CAfile "$out/permissions_ca.pem" -out /dev/null >/dev/null 2>&1; then
    rm -f "$tmp"; echo "kept    $p7s"; return
  fi
  mv "$tmp" "$xml"
  ossl smime -sign -in "$xml" -text -out "$p7s" -signer "$out/permissions_ca.pem" -inkey "$out/private/permissions_ca.key"
  echo "signed  $p7s"
}

# Topic names: common/dds/include/skyforge/dds/dds.h (kTransitionsTopic, ...).
all_topics=(transitions episodes sample_requests sample_batches priority_updates replay_flow
            policy_weights curriculum_stage actor_stats replay_stats learner_stats evaluations)
domains="<id_range><min>$dmin</min><max>$dmax</max></id_range>"

# Governance: only authenticated participants join; discovery and liveliness are encrypted,
# every RTPS message is signed (origin authentication, no injection of heartbeats/acknacks by
# a non-member), and every Skyforge topic is access-controlled both ways with encrypted
# payloads and signed submessages. Topics without a rule may not be created at all.
{
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Skyforge DDS Security governance (deploy/security.sh). Signed copy: governance.p7s. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>$domains</domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
EOF
  for t in "${all_topics[@]}"; do
    cat <<EOF
        <topic_rule>
          <topic_expression>skyforge/$t</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
EOF
  done
  cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
} | write_signed "$out/governance"

# Permissions per role: what each process publishes and subscribes (the TopicWriter and
# TopicReader declarations in actor/, learner/, replay/ tools and monitor/tools/monitor_main.cpp).
# A process that declares an endpoint not listed here fails at start ("cannot create reader on
# skyforge/X", Fast DDS: "topic not found in allow rule"): add it here with the endpoint.
# Actors read learner_stats as the learner's heartbeat.
declare -A pub sub
pub[actor]="transitions episodes actor_stats"
sub[actor]="policy_weights curriculum_stage replay_flow learner_stats"
pub[learner]="policy_weights curriculum_stage learner_stats sample_requests priority_updates evaluations"
sub[learner]="sample_batches episodes actor_stats"
pub[replay]="sample_batches replay_flow replay_stats"
sub[replay]="transitions sample_requests priority_updates"
pub[monitor]=""
sub[monitor]="actor_stats replay_stats learner_stats evaluations"

topics_xml() { local t; for t in $1; do printf '              <topic>skyforge/%s</topic>\n' "$t"; done; }
dds_time() { date -u -d "$1" +%Y-%m-%dT%H:%M:%S; }
for r in "${ids[@]}"; do
  d="$out/$r" role="$(role_of "$r")"
  # The subject exactly as the certificate holds it, in RFC 2253 order (Fast DDS compares it
  # with the certificate's; a mismatch fails create_participant without a reason).
  subject="$(openssl x509 -in "$d/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')"
  # The grant is valid as long as the certificate (so the document only changes with it).
  nb="$(dds_time "$(openssl x509 -in "$d/cert.pem" -noout -startdate | cut -d= -f2)")"
  na="$(dds_time "$(openssl x509 -in "$d/cert.pem" -noout -enddate | cut -d= -f2)")"
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Skyforge DDS Security permissions of $r (role $role, deploy/security.sh). Signed copy: permissions.p7s. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="skyforge_$r">
      <subject_name>$subject</subject_name>
      <validity><not_before>$nb</not_before><not_after>$na</not_after></validity>
      <allow_rule>
        <domains>$domains</domains>
EOF
    if [[ -n "${pub[$role]}" ]]; then
      printf '        <publish>\n          <topics>\n%s\n          </topics>\n        </publish>\n' "$(topics_xml "${pub[$role]}")"
    fi
    if [[ -n "${sub[$role]}" ]]; then
      printf '        <subscribe>\n          <topics>\n%s\n          </topics>\n        </subscribe>\n' "$(topics_xml "${sub[$role]}")"
    fi
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } | write_signed "$d/permissions"
done
chmod 600 "$out"/*/key.pem
echo "security.sh: DDS Security files for domains $dmin-$dmax in $out (use --security $out): identities ${ids[*]}"
if [[ $crl_signed -eq 1 ]]; then
  echo "security.sh: copy $crl to every host and restart every process there (each reads it at its start)"
fi
