// Every figure opens at full size in a tab of its own.
document.addEventListener("DOMContentLoaded", function () {
  document.querySelectorAll("div.cell_output img").forEach(function (img) {
    if (img.closest("a")) return;
    var a = document.createElement("a");
    a.href = img.src;
    a.target = "_blank";
    a.title = "open at full size";
    img.parentNode.insertBefore(a, img);
    a.appendChild(img);
  });
});
