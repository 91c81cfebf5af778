// Sign-in: exchange username and password for a token, keep it in this tab, go where the visitor was going.
import { $, api, pageReady, signIn } from "/static/js/api.js";

/** Only a path on this site: a crafted ?next= must not send the visitor elsewhere. */
function nextPage() {
  const next = new URLSearchParams(location.search).get("next") || "/";
  return next.startsWith("/") && !next.startsWith("//") && !next.startsWith("/signin") ? next : "/";
}

const failedSignOut = sessionStorage.getItem("neckstudy.signout-error");
if (failedSignOut) {
  sessionStorage.removeItem("neckstudy.signout-error");
  $("#signed-out").textContent = `Signed out of this tab, but the server did not revoke the token: ${failedSignOut}`;
  $("#signed-out").hidden = false;
}

$("#signin").addEventListener("submit", async (event) => {
  event.preventDefault();
  const error = $("#signin-error");
  error.hidden = true;
  $("#signin-submit").disabled = true;
  try {
    const body = { username: $("#username").value, password: $("#password").value };
    const { access_token: accessToken } = await api("/auth/token", { method: "POST", body, auth: false });
    const user = await api("/auth/me", { auth: false, headers: { Authorization: `Bearer ${accessToken}` } });
    signIn(accessToken, user);
    location.assign(nextPage());
  } catch (failure) {
    error.textContent = `Sign-in failed: ${failure.reason ?? failure.message}`;
    error.hidden = false;
  } finally {
    $("#signin-submit").disabled = false;
  }
});
pageReady();
