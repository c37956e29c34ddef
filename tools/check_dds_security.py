"""Does DDS security (SROS2) work with the ROS wheels installed here? Prints the verdict; exit 0 if it does.

    tools/run.sh python tools/check_dds_security.py

Starts one node with ROS_SECURITY_ENABLE=true, ROS_SECURITY_STRATEGY=Enforce and an enclave whose six files are
placeholders. A Fast DDS built with its security plugins refuses the placeholders (a certificate error); one built
without them refuses any enclave ("doesn't have the security libraries"). Either way no insecure node starts.
"""
import os
import subprocess
import sys
import tempfile

ENCLAVE_FILES = ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s",
                 "permissions.p7s")  # what rmw_fastrtps reads from an enclave directory
NODE = "import rclpy; rclpy.init(); rclpy.create_node('security_probe'); print('NODE STARTED')"


def try_secure_node(keystore: str, strategy: str = "Enforce", timeout: float = 30.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY=strategy,
               ROS_SECURITY_KEYSTORE=keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/knit")
    return subprocess.run([sys.executable, "-c", NODE], env=env, capture_output=True, text=True, timeout=timeout)


def placeholder_keystore(root: str) -> str:
    enclave = os.path.join(root, "enclaves", "knit")
    os.makedirs(enclave)
    for name in ENCLAVE_FILES:
        with open(os.path.join(enclave, name), "w") as f:
            f.write(f"placeholder {name}\n")
    return root


def main():
    with tempfile.TemporaryDirectory() as tmp:
        r = try_secure_node(placeholder_keystore(tmp))
    out = r.stdout + r.stderr
    if "doesn't have the security libraries" in out:
        print("DDS security: NOT available. The installed Fast DDS (ros-fastrtps wheel) is built without its "
              "security plugins (SECURITY=OFF); a node with ROS_SECURITY_ENABLE=true fails to start:")
        print("  " + next(ln for ln in out.splitlines() if "security libraries" in ln).strip())
        return 1
    if "NODE STARTED" in out:
        print("DDS security: NOT enforced: a node started with placeholder credentials")
        return 1
    print("DDS security: the plugins are present (placeholder credentials were refused):")
    print("  " + (out.strip().splitlines() or ["(no output)"])[-1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
